//! The device's side: subscribes to the crossing services on the device's
//! iceoryx2 root and puts what arrives to Zenoh: the newest message of a
//! latest-value service, every record of a stream (in batches). It only
//! ever reads locally (subscribers, which never hold up tendond's
//! publishers: a stream subscriber that falls behind loses its oldest
//! records) and only ever writes to Zenoh: nothing that arrives over the
//! network reaches this host's services.

use std::time::Duration;

use iceoryx2::prelude::*;
use zenoh::Wait;

use crate::crossing::{CROSSING, DeviceEnd};
use crate::summary::{LogClock, ServiceCounts, Summary};
use crate::{BridgeError, Context, stop_requested};

/// How often the streams (which have no wake-up event) are read, and the
/// stop flag looked at: two telemetry records per payload at 100 Hz.
const POLL: Duration = Duration::from_millis(20);

/// The Zenoh side of one service; its iceoryx2 end lives apart, borrowed by
/// the WaitSet while the loop runs.
struct Route<'s> {
    publisher: zenoh::pubsub::Publisher<'s>,
    /// Bytes of one message, and of one payload at the most.
    size_bytes: usize,
    max_payload_bytes: usize,
    counts: ServiceCounts,
}

/// Runs until SIGINT/SIGTERM.
pub fn run(cx: &Context<'_>) -> Result<Summary, BridgeError> {
    let (node, session, instance) = (cx.node, cx.session, cx.instance);
    let mut routes = Vec::with_capacity(CROSSING.len());
    let mut ends = Vec::with_capacity(CROSSING.len());
    for crossing in CROSSING {
        ends.push(crossing.open_device(node, instance)?);
        let counts = ServiceCounts::new(crossing, instance);
        // Express: a payload goes out at once instead of waiting to be
        // batched by Zenoh (streams are batched here). Drop: a slow network
        // loses payloads, never stalls us.
        let publisher = session
            .declare_publisher(counts.key.clone())
            .express(true)
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("publisher on `{}`: {e}", counts.key)))?;
        routes.push(Route {
            publisher,
            size_bytes: crossing.size_bytes,
            max_payload_bytes: crossing.max_payload_bytes(),
            counts,
        });
    }
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| BridgeError::Ipc(format!("waitset: {e:?}")))?;
    let mut guards = Vec::with_capacity(ends.len());
    for (end, route) in ends.iter().zip(&routes) {
        if let Some(listener) = end.listener() {
            let guard = waitset
                .attach_notification(listener)
                .map_err(|e| BridgeError::Ipc(format!("attach {}: {e:?}", route.counts.service)))?;
            guards.push(guard);
        }
    }
    // A stream subscriber's buffer at the most (the ends bound what they take).
    let mut buf = Vec::new();
    let mut log = LogClock::new(cx.log_every);
    while !stop_requested() {
        // The callback has nothing to do: every wake-up ends in one pass
        // over all routes below, which also drains the listeners.
        let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL);
        for (end, route) in ends.iter().zip(&mut routes) {
            forward(node, end.as_ref(), route, &mut buf);
        }
        log.tick(|| summary(instance, &routes));
    }
    drop(guards);
    Ok(summary(instance, &routes))
}

fn forward(
    node: &Node<ipc::Service>,
    end: &dyn DeviceEnd,
    route: &mut Route<'_>,
    buf: &mut Vec<u8>,
) {
    buf.clear();
    match end.take(node, buf) {
        Ok(0) => {}
        Ok(_) => {
            for payload in buf.chunks(route.max_payload_bytes) {
                match route.publisher.put(payload).wait() {
                    Ok(()) => route.counts.forwarded += (payload.len() / route.size_bytes) as u64,
                    Err(_) => route.counts.errors += 1,
                }
            }
        }
        Err(_) => route.counts.errors += 1,
    }
}

fn summary(instance: &str, routes: &[Route<'_>]) -> Summary {
    let services = routes.iter().map(|r| r.counts.clone()).collect();
    Summary::new("device", instance, services)
}

//! The device's side: subscribes to the crossing services on the device's
//! iceoryx2 root and puts each new message to Zenoh. It only ever reads
//! locally (a subscriber of a latest-value service, which never holds up
//! tendond's publisher) and only ever writes to Zenoh: nothing that arrives
//! over the network reaches this host's services.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use zenoh::Wait;

use crate::crossing::{CROSSING, DeviceEnd};
use crate::summary::{ServiceCounts, Summary};
use crate::{BridgeError, stop_requested};

/// How often the loop looks at the stop flag when nothing arrives.
const STOP_POLL: Duration = Duration::from_millis(200);

/// The Zenoh side of one service; its iceoryx2 end lives apart, borrowed by
/// the WaitSet while the loop runs.
struct Route<'s> {
    publisher: zenoh::pubsub::Publisher<'s>,
    counts: ServiceCounts,
}

/// Runs until SIGINT/SIGTERM; `log_every` prints the counts that often.
pub fn run(
    node: &Node<ipc::Service>,
    session: &zenoh::Session,
    instance: &str,
    log_every: Option<Duration>,
) -> Result<Summary, BridgeError> {
    let mut routes = Vec::with_capacity(CROSSING.len());
    let mut ends = Vec::with_capacity(CROSSING.len());
    for crossing in CROSSING {
        ends.push(crossing.open_device(node, instance)?);
        let key = crossing.key(instance);
        // Express: a message goes out at once instead of waiting to be
        // batched. Drop: a slow network loses messages, never stalls us.
        let publisher = session
            .declare_publisher(key.clone())
            .express(true)
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("publisher on `{key}`: {e}")))?;
        let counts = ServiceCounts {
            service: crossing.service_name(instance),
            key,
            ..ServiceCounts::default()
        };
        routes.push(Route { publisher, counts });
    }
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| BridgeError::Ipc(format!("waitset: {e:?}")))?;
    let mut guards = Vec::with_capacity(ends.len());
    for (end, route) in ends.iter().zip(&routes) {
        let guard = waitset
            .attach_notification(end.listener())
            .map_err(|e| BridgeError::Ipc(format!("attach {}: {e:?}", route.counts.service)))?;
        guards.push(guard);
    }
    let mut buf = Vec::new();
    let mut last_log = Instant::now();
    while !stop_requested() {
        // The callback has nothing to do: every wake-up ends in one pass
        // over all routes below, which also drains the listeners.
        let _ = waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, STOP_POLL);
        for (end, route) in ends.iter().zip(&mut routes) {
            forward(end.as_ref(), route, &mut buf);
        }
        if log_every.is_some_and(|every| last_log.elapsed() >= every) {
            last_log = Instant::now();
            eprint!("{}", summary(instance, &routes).lines());
        }
    }
    drop(guards);
    Ok(summary(instance, &routes))
}

fn forward(end: &dyn DeviceEnd, route: &mut Route<'_>, buf: &mut Vec<u8>) {
    match end.take_newest(buf) {
        Ok(true) => match route.publisher.put(buf.as_slice()).wait() {
            Ok(()) => route.counts.forwarded += 1,
            Err(_) => route.counts.errors += 1,
        },
        Ok(false) => {}
        Err(_) => route.counts.errors += 1,
    }
}

fn summary(instance: &str, routes: &[Route<'_>]) -> Summary {
    Summary {
        side: "device",
        instance: instance.to_owned(),
        services: routes.iter().map(|r| r.counts.clone()).collect(),
    }
}

//! The remote side: subscribes to the device's keys on Zenoh and publishes
//! each message, unchanged, on the same-named service of this host's
//! iceoryx2 root, as the only publisher there, with the protocol's own
//! settings: `tendond status` (and any other reader) opens it as it would on
//! the device. It never subscribes locally, so nothing published on this
//! host goes back to the device.

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use zenoh::Wait;

use crate::crossing::{CROSSING, RejectOrFail, RemoteEnd};
use crate::summary::{ServiceCounts, Summary};
use crate::{BridgeError, stop_requested};

/// How often the loop looks at the stop flag when nothing arrives.
const STOP_POLL: Duration = Duration::from_millis(200);
/// Messages held between Zenoh's threads and this one; at 100 Hz, seconds.
const QUEUE_LEN: usize = 1024;

/// One payload as it came from Zenoh, tagged with its route.
type Arrival = (usize, Vec<u8>);

struct Route {
    end: Box<dyn RemoteEnd>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    counts: ServiceCounts,
}

/// Runs until SIGINT/SIGTERM; `log_every` prints the counts that often.
pub fn run(
    node: &Node<ipc::Service>,
    session: &zenoh::Session,
    instance: &str,
    log_every: Option<Duration>,
) -> Result<Summary, BridgeError> {
    let (tx, rx) = sync_channel::<Arrival>(QUEUE_LEN);
    let dropped = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut routes = Vec::with_capacity(CROSSING.len());
    for (index, crossing) in CROSSING.iter().enumerate() {
        let end = crossing.open_remote(node, instance)?;
        let key = crossing.key(instance);
        let subscriber = subscribe(session, &key, index, tx.clone(), dropped.clone())?;
        routes.push(Route {
            end,
            _subscriber: subscriber,
            counts: ServiceCounts {
                service: crossing.service_name(instance),
                key,
                ..ServiceCounts::default()
            },
        });
    }
    drop(tx);
    pump(&rx, &mut routes, instance, log_every);
    // Queue overflow is not per route (Zenoh's threads only see the queue).
    if let Some(first) = routes.first_mut() {
        first.counts.rejected += dropped.load(std::sync::atomic::Ordering::Relaxed);
    }
    Ok(summary(instance, &routes))
}

fn subscribe(
    session: &zenoh::Session,
    key: &str,
    index: usize,
    tx: SyncSender<Arrival>,
    dropped: std::sync::Arc<std::sync::atomic::AtomicU64>,
) -> Result<zenoh::pubsub::Subscriber<()>, BridgeError> {
    session
        .declare_subscriber(key.to_owned())
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes().into_owned();
            // iceoryx2 ports stay on the thread that opened them: hand over.
            if let Err(TrySendError::Full(_)) = tx.try_send((index, bytes)) {
                dropped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .wait()
        .map_err(|e| BridgeError::Zenoh(format!("subscriber on `{key}`: {e}")))
}

fn pump(rx: &Receiver<Arrival>, routes: &mut [Route], instance: &str, log_every: Option<Duration>) {
    let mut last_log = Instant::now();
    while !stop_requested() {
        match rx.recv_timeout(STOP_POLL) {
            Ok((index, bytes)) => {
                if let Some(route) = routes.get_mut(index) {
                    match route.end.publish_bytes(&bytes) {
                        Ok(()) => route.counts.forwarded += 1,
                        Err(RejectOrFail::WrongSize { .. }) => route.counts.rejected += 1,
                        Err(RejectOrFail::Publish(_)) => route.counts.errors += 1,
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if log_every.is_some_and(|every| last_log.elapsed() >= every) {
            last_log = Instant::now();
            eprint!("{}", summary(instance, routes).lines());
        }
    }
}

fn summary(instance: &str, routes: &[Route]) -> Summary {
    Summary {
        side: "remote",
        instance: instance.to_owned(),
        services: routes.iter().map(|r| r.counts.clone()).collect(),
    }
}

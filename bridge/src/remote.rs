//! The remote side: subscribes to the device's keys on Zenoh and publishes
//! each message, unchanged, on the same-named service of this host's
//! iceoryx2 root, as the only publisher there, with the protocol's own
//! settings: `tendond status` and `tendond watch` (and any other reader)
//! open it as they would on the device. What arrives is treated as hostile:
//! a payload of the wrong size, or with a message that fails the checks
//! its local reader applies, is counted and dropped. It never subscribes
//! locally, so nothing published on this host goes back to the device.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::time::Duration;

use zenoh::Wait;

use crate::crossing::{CROSSING, Crossing, RemoteEnd};
use crate::summary::{LogClock, ServiceCounts, Summary};
use crate::{BridgeError, Context, stop_requested};

/// How often the loop looks at the stop flag when nothing arrives.
const STOP_POLL: Duration = Duration::from_millis(200);
/// Payloads held between Zenoh's threads and this one: seconds of the
/// 100 Hz stream, and at most this many of the largest payload in memory.
const QUEUE_LEN: usize = 256;

/// One payload as it came from Zenoh, tagged with its route.
type Arrival = (usize, Vec<u8>);

/// What Zenoh's threads count for a route before the payload is queued.
#[derive(Default)]
struct Gate {
    /// Larger than the crossing's largest payload: refused uncopied.
    oversized: AtomicU64,
    /// The queue was full.
    queue_full: AtomicU64,
}

struct Route {
    end: Box<dyn RemoteEnd>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    gate: Arc<Gate>,
    counts: ServiceCounts,
}

impl Route {
    /// This thread's counts with those of Zenoh's threads.
    fn counts(&self) -> ServiceCounts {
        let mut c = self.counts.clone();
        c.rejected += self.gate.oversized.load(Relaxed);
        c.dropped += self.gate.queue_full.load(Relaxed);
        c
    }
}

/// Runs until SIGINT/SIGTERM.
pub fn run(cx: &Context<'_>) -> Result<Summary, BridgeError> {
    let (node, session, instance) = (cx.node, cx.session, cx.instance);
    let (tx, rx) = sync_channel::<Arrival>(QUEUE_LEN);
    let mut routes = Vec::with_capacity(CROSSING.len());
    for (index, crossing) in CROSSING.iter().enumerate() {
        let end = crossing.open_remote(node, instance)?;
        let counts = ServiceCounts::new(crossing, instance);
        let gate = Arc::new(Gate::default());
        let subscriber = subscribe(session, crossing, &counts.key, (index, tx.clone()), &gate)?;
        routes.push(Route {
            end,
            _subscriber: subscriber,
            gate,
            counts,
        });
    }
    drop(tx);
    pump(&rx, &mut routes, cx);
    Ok(summary(instance, &routes))
}

fn subscribe(
    session: &zenoh::Session,
    crossing: &Crossing,
    key: &str,
    (index, tx): (usize, SyncSender<Arrival>),
    gate: &Arc<Gate>,
) -> Result<zenoh::pubsub::Subscriber<()>, BridgeError> {
    let max_bytes = crossing.max_payload_bytes();
    let gate = Arc::clone(gate);
    session
        .declare_subscriber(key.to_owned())
        .callback(move |sample| {
            let payload = sample.payload();
            if payload.len() > max_bytes {
                gate.oversized.fetch_add(1, Relaxed);
                return;
            }
            // iceoryx2 ports stay on the thread that opened them: hand over.
            let bytes = payload.to_bytes().into_owned();
            if let Err(TrySendError::Full(_)) = tx.try_send((index, bytes)) {
                gate.queue_full.fetch_add(1, Relaxed);
            }
        })
        .wait()
        .map_err(|e| BridgeError::Zenoh(format!("subscriber on `{key}`: {e}")))
}

fn pump(rx: &Receiver<Arrival>, routes: &mut [Route], cx: &Context<'_>) {
    let mut log = LogClock::new(cx.log_every);
    while !stop_requested() {
        match rx.recv_timeout(STOP_POLL) {
            Ok((index, bytes)) => {
                if let Some(route) = routes.get_mut(index) {
                    match route.end.publish_payload(&bytes) {
                        Ok(n) => route.counts.forwarded += n as u64,
                        Err(e) if e.is_rejection() => route.counts.rejected += 1,
                        Err(_) => route.counts.errors += 1,
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        log.tick(|| summary(cx.instance, routes));
    }
}

fn summary(instance: &str, routes: &[Route]) -> Summary {
    Summary::new(
        "remote",
        instance,
        routes.iter().map(Route::counts).collect(),
    )
}

//! The hand-off between the housekeeper, which checks a change and builds
//! its controller, and the control thread, which swaps it in before the
//! update of a decision tick: two single-slot wait-free rings (rtrb), one
//! carrying the ready controller in, one carrying the old one back so that
//! it is dropped off the control thread. The control thread's side moves
//! pointers and fields only: no allocation, no lock, no system call.

use control::Controller;
use rtrb::{Consumer, Producer, RingBuffer};

/// A change on its way in.
pub struct Change {
    pub id: u64,
    /// Built with the changed settings: it owns the limits and the belief.
    pub controller: Box<Controller>,
    /// Carry the running mass estimate over (the mass believed is unchanged).
    pub keeps_mass: bool,
}

/// The controller a change replaced, on its way out, and where the change took effect.
pub struct Retired {
    pub id: u64,
    /// The decision tick whose update was the first with the change; None
    /// when no plant was connected (then it holds from the next plant's first tick).
    pub tick: Option<u64>,
    pub controller: Box<Controller>,
}

/// The housekeeper's ends.
pub struct ServerEnd {
    pub changes: Producer<Change>,
    pub retired: Consumer<Retired>,
}

/// The control thread's ends.
pub struct LoopEnd {
    changes: Consumer<Change>,
    retired: Producer<Retired>,
    /// A retired controller the full ring could not take yet (never expected:
    /// the housekeeper sends a change only when the last one came back).
    unsent: Option<Retired>,
}

/// One change in flight at a time: each ring holds one.
pub fn channel() -> (ServerEnd, LoopEnd) {
    let (changes_tx, changes_rx) = RingBuffer::new(1);
    let (retired_tx, retired_rx) = RingBuffer::new(1);
    (
        ServerEnd {
            changes: changes_tx,
            retired: retired_rx,
        },
        LoopEnd {
            changes: changes_rx,
            retired: retired_tx,
            unsent: None,
        },
    )
}

impl LoopEnd {
    /// Swaps in a waiting change, if any: `controller` becomes the new one
    /// (having taken over the person's state), with its own limits; the old
    /// controller goes back. Returns whether a change was applied.
    #[inline]
    pub fn apply(&mut self, controller: &mut Controller, tick: Option<u64>) -> bool {
        self.send_unsent();
        if self.unsent.is_some() {
            return false;
        }
        let Ok(mut change) = self.changes.pop() else {
            return false;
        };
        std::mem::swap(controller, &mut *change.controller);
        controller.take_over_from(&mut change.controller, change.keeps_mass);
        self.unsent = Some(Retired {
            id: change.id,
            tick,
            controller: change.controller,
        });
        self.send_unsent();
        true
    }

    /// Sends back the retired controller kept for lack of room, if any.
    #[inline]
    pub fn send_unsent(&mut self) {
        if let Some(r) = self.unsent.take()
            && let Err(rtrb::PushError::Full(r)) = self.retired.push(r)
        {
            self.unsent = Some(r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use control::{ControllerConfig, ControllerKind};
    use model::{HalfSine, Params};

    fn controller(kind: ControllerKind, threshold_n: f64) -> Controller {
        let mut config = ControllerConfig::default();
        config.limits.threshold_n = threshold_n;
        Controller::new(kind, &config, &Params::default(), HalfSine::new(1.0, 0.4)).unwrap()
    }

    #[test]
    fn a_change_is_swapped_in_without_allocating_and_the_old_one_comes_back() {
        let (mut server, mut lp) = channel();
        let mut in_force = controller(ControllerKind::Nmpc, 3000.0);
        // Nothing waiting: nothing changes.
        assert!(!lp.apply(&mut in_force, Some(1)));
        let mut changed = controller(ControllerKind::Pd, 2800.0);
        let mut config = changed.config().clone();
        config.limits.actuator_max_n = 900.0;
        changed = Controller::new(
            ControllerKind::Pd,
            &config,
            &Params::default(),
            HalfSine::new(1.0, 0.4),
        )
        .unwrap();
        let change = Change {
            id: 7,
            controller: Box::new(changed),
            keeps_mass: true,
        };
        assert!(server.changes.push(change).is_ok());
        let (applied, allocations) =
            crate::control_loop::counted_allocations(|| lp.apply(&mut in_force, Some(42)));
        assert!(applied);
        assert_eq!(allocations, 0, "the control thread's side allocated");
        assert_eq!(in_force.kind(), ControllerKind::Pd);
        assert_eq!(in_force.config().limits.threshold_n, 2800.0);
        // The limits came with the controller that owns them.
        assert_eq!(in_force.config().limits.actuator_max_n, 900.0);
        let Ok(back) = server.retired.pop() else {
            panic!("the old controller comes back")
        };
        assert_eq!((back.id, back.tick), (7, Some(42)));
        assert_eq!(back.controller.kind(), ControllerKind::Nmpc);
        assert!(!lp.apply(&mut in_force, Some(43)));
    }

    #[test]
    fn a_full_return_ring_holds_the_next_change_back() {
        let (mut server, mut lp) = channel();
        let mut in_force = controller(ControllerKind::Nmpc, 3000.0);
        for (id, threshold_n) in [(1, 2900.0), (2, 2800.0)] {
            let change = Change {
                id,
                controller: Box::new(controller(ControllerKind::Nmpc, threshold_n)),
                keeps_mass: true,
            };
            assert!(server.changes.push(change).is_ok());
            assert!(lp.apply(&mut in_force, None));
        }
        // The first retired controller was never collected: the second
        // waits in the loop's slot, and no third change is taken.
        let third = Change {
            id: 3,
            controller: Box::new(controller(ControllerKind::Nmpc, 2700.0)),
            keeps_mass: true,
        };
        assert!(server.changes.push(third).is_ok());
        assert!(!lp.apply(&mut in_force, None));
        assert_eq!(in_force.config().limits.threshold_n, 2800.0);
        assert_eq!(server.retired.pop().ok().map(|r| r.id), Some(1));
        assert!(lp.apply(&mut in_force, None));
        assert_eq!(server.retired.pop().ok().map(|r| r.id), Some(2));
        assert_eq!(in_force.config().limits.threshold_n, 2700.0);
    }
}

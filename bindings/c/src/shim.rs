//! TEMPORARY: DeviceLink::publish_at / wait_command as DEVICE-API.md gives
//! them, until they land on main (then this file goes).
use device::{DeviceLink, Measurement, TickStamp};
use protocol::{PublishError, SensorSample};

pub trait Lockstep {
    fn publish_at(&mut self, m: &Measurement, device_ns: u64)
    -> Result<SensorSample, PublishError>;
    fn wait_command(&mut self, timeout: std::time::Duration) -> bool;
}

impl Lockstep for DeviceLink {
    fn publish_at(
        &mut self,
        m: &Measurement,
        device_ns: u64,
    ) -> Result<SensorSample, PublishError> {
        self.take_commands(device_ns);
        if self.core().next_is_decision_tick() {
            self.resolve(device_ns);
        }
        self.publish_with(m, device_ns, TickStamp::Publish, false, |_| {})
    }

    fn wait_command(&mut self, timeout: std::time::Duration) -> bool {
        let give_up = std::time::Instant::now() + timeout;
        loop {
            let Some(tick) = self.core().watchdog().outstanding() else {
                return false;
            };
            self.take_commands(tick.intended_ns);
            if self.core().watchdog().outstanding_answered() {
                return true;
            }
            let left = give_up.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return false;
            }
            let _ = self
                .command_listener()
                .timed_wait(|_| {}, left.min(std::time::Duration::from_millis(10)));
        }
    }
}

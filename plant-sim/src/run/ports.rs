//! The plant's iceoryx2 ports: it publishes samples and the excitation
//! profile and subscribes to commands. Opened on the plant thread, which is
//! the only one that uses them (`ipc::Service` ports cannot move).

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use protocol::ipc::open_data_service;
use protocol::{
    ActuatorCommand, ExcitationProfile, IpcOptions, LatestPublisher, LatestSubscriber, OpenError,
    SensorSample, ServiceNames, create_node, open_latest_publisher, open_latest_subscriber,
};

pub struct Ports {
    pub sensor: LatestPublisher<SensorSample>,
    pub profile: LatestPublisher<ExcitationProfile>,
    pub command: LatestSubscriber<ActuatorCommand>,
    command_service: publish_subscribe::PortFactory<ipc::Service, ActuatorCommand, ()>,
    sensor_service: publish_subscribe::PortFactory<ipc::Service, SensorSample, ()>,
    _node: Node<ipc::Service>,
}

impl Ports {
    /// Opens everything of `instance`; iceoryx2's own signal handling is off
    /// (the plant installs its own handler).
    pub fn open(instance: &str, options: &IpcOptions) -> Result<Self, OpenError> {
        let names = ServiceNames::new(instance)?;
        let options = IpcOptions {
            signal_handling: SignalHandlingMode::Disabled,
            ..options.clone()
        };
        let node = create_node("plant-sim", &options)?;
        let sensor = open_latest_publisher::<SensorSample>(&node, &names.sensor)?;
        let profile = open_latest_publisher::<ExcitationProfile>(&node, &names.profile)?;
        let command = open_latest_subscriber::<ActuatorCommand>(&node, &names.command)?;
        let command_service = open_data_service::<ActuatorCommand>(&node, &names.command)?;
        let sensor_service = open_data_service::<SensorSample>(&node, &names.sensor)?;
        Ok(Self {
            sensor,
            profile,
            command,
            command_service,
            sensor_service,
            _node: node,
        })
    }

    /// Whether a controller is there: someone publishes commands and
    /// subscribes to samples.
    pub fn controller_present(&self) -> bool {
        self.command_service.dynamic_config().number_of_publishers() >= 1
            && self.sensor_service.dynamic_config().number_of_subscribers() >= 1
    }

    /// The command listener's descriptor, to wait on with a deadline.
    pub fn command_fd(&self) -> i32 {
        // SAFETY: the descriptor stays owned by the listener, which outlives
        // every use (both live in `self`); it is only polled, never closed.
        unsafe { self.command.listener().file_descriptor().native_handle() }
    }
}

//! The plant's end of the protocol: a device link, as a real driver has, plus
//! the excitation profile of the paper's oracle mode (a device has no such
//! message). Opened on the plant thread, which is the only one that uses
//! them (`ipc::Service` ports cannot move).

use device::{DeviceLink, LinkConfig};
use iceoryx2::prelude::*;
use protocol::{
    ExcitationProfile, IpcOptions, LatestPublisher, OpenError, ServiceNames, open_latest_publisher,
};

pub struct Ports {
    pub link: DeviceLink,
    pub profile: LatestPublisher<ExcitationProfile>,
}

impl Ports {
    /// Opens everything of `instance`; iceoryx2's own signal handling is off
    /// (the plant installs its own handler).
    pub fn open(
        instance: &str,
        options: &IpcOptions,
        config: LinkConfig,
    ) -> Result<Self, OpenError> {
        let names = ServiceNames::new(instance)?;
        let options = IpcOptions {
            signal_handling: SignalHandlingMode::Disabled,
            ..options.clone()
        };
        let link = DeviceLink::open("plant-sim", instance, &options, config)?;
        let profile = open_latest_publisher::<ExcitationProfile>(link.node(), &names.profile)?;
        Ok(Self { link, profile })
    }
}

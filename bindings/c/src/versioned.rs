//! Reading a caller's versioned struct (`tendon_device_config`,
//! `tendon_emg_settings`): both begin with `struct_size` and `version`, and
//! are read whole only once both say the caller was compiled against this
//! library's layout.

use crate::error::{Failure, TENDON_E_VERSION, fail};
use crate::types::{
    TENDON_DEVICE_CONFIG_VERSION, TENDON_EMG_SETTINGS_VERSION, tendon_device_config,
    tendon_emg_settings,
};
use std::mem::offset_of;

/// A C struct whose first two fields are `struct_size: u32` and `version: u32`.
pub(crate) trait Versioned: Copy {
    /// The argument's name in messages ("config").
    const ARGUMENT: &'static str;
    const TYPE_NAME: &'static str;
    /// The version this library reads.
    const VERSION: u32;
    /// How a caller comes by a struct of the right size.
    const HINT: &'static str;
}

impl Versioned for tendon_device_config {
    const ARGUMENT: &'static str = "config";
    const TYPE_NAME: &'static str = "tendon_device_config";
    const VERSION: u32 = TENDON_DEVICE_CONFIG_VERSION;
    const HINT: &'static str =
        "built against another tendon_device.h? fill it with tendon_device_config_default";
}

impl Versioned for tendon_emg_settings {
    const ARGUMENT: &'static str = "settings";
    const TYPE_NAME: &'static str = "tendon_emg_settings";
    const VERSION: u32 = TENDON_EMG_SETTINGS_VERSION;
    const HINT: &'static str = "fill it with tendon_emg_settings_default";
}

const _: () = assert!(
    offset_of!(tendon_device_config, struct_size) == 0
        && offset_of!(tendon_device_config, version) == 4
        && offset_of!(tendon_emg_settings, struct_size) == 0
        && offset_of!(tendon_emg_settings, version) == 4
);

/// The caller's struct, read only as far as its `struct_size` says it is:
/// a size or version other than ours is TENDON_E_VERSION, naming the field.
///
/// # Safety
/// `p` points to at least `struct_size` readable bytes, the first two
/// fields being `struct_size` and `version`.
pub(crate) unsafe fn read_versioned<T: Versioned>(
    function: &str,
    p: *const T,
) -> Result<T, Failure> {
    // SAFETY: every version of T begins with these two u32 (asserted above).
    let [size, version] = unsafe { p.cast::<[u32; 2]>().read_unaligned() };
    let ours = size_of::<T>();
    if size as usize != ours {
        return Err(fail(
            function,
            TENDON_E_VERSION,
            format_args!(
                "{}->struct_size = {size}, this library's {} has {ours} bytes ({})",
                T::ARGUMENT,
                T::TYPE_NAME,
                T::HINT
            ),
        ));
    }
    if version != T::VERSION {
        return Err(fail(
            function,
            TENDON_E_VERSION,
            format_args!(
                "{}->version = {version}, this library reads version {}",
                T::ARGUMENT,
                T::VERSION
            ),
        ));
    }
    // SAFETY: the caller's struct has exactly our size.
    Ok(unsafe { p.read_unaligned() })
}

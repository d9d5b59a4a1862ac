//! `tendon_device`: a handle on one device::DeviceLink, and the calls on it.
//!
//! The handle remembers the thread that opened it: iceoryx2's ports cannot
//! move between threads, so every call from another thread is refused
//! (`TENDON_E_WRONG_THREAD`) before it touches the link. `tendon_device_close`
//! drops the link but keeps the handle's few bytes (a tombstone), so a call
//! on a closed handle reads valid memory and is refused (`TENDON_E_CLOSED`)
//! instead of being a use after free. The cost is a bounded leak of
//! the handle's 24 bytes per link ever opened.

use crate::error::{
    Failure, TENDON_E_ARGUMENT, TENDON_E_CLOSED, TENDON_E_EMPTY, TENDON_E_IPC, TENDON_E_TIMEOUT,
    TENDON_E_WRONG_THREAD, boundary, fail, null_argument, tendon_result,
};
use crate::handle::{checked, handle, new_handle};
use crate::out_ptr::{check_out, fill_default};
use crate::types::{tendon_counters, tendon_device_config, tendon_event, tendon_link_status};
use crate::versioned::read_versioned;
use device::{CheckMeasurement, DeviceLink, LinkConfig, Measurement};
use protocol::{IpcOptions, OpenError, SampleLimits};
use std::cell::UnsafeCell;
use std::ffi::{CStr, c_char};
use std::thread::ThreadId;
use std::time::Duration;

/// "tendevic": tells a device handle from any other pointer the library made.
const DEVICE_MAGIC: u64 = u64::from_le_bytes(*b"tendevic");

/// The largest device time a call may name [ns]: the protocol's largest
/// plant time (1e7 s), so that no deadline or ramp sum can overflow.
const MAX_DEVICE_NS: u64 = 10_000_000 * 1_000_000_000;

/// A device link for C; opaque. Created by tendon_device_open, used only on
/// the thread that opened it, ended by tendon_device_close.
pub struct tendon_device {
    magic: u64,
    owner: ThreadId,
    /// Only ever touched by `owner`; `None` once closed.
    link: UnsafeCell<Option<Box<DeviceLink>>>,
}

handle!(tendon_device, DEVICE_MAGIC, "device");

// The tombstone that docs/drivers.md and tendon_device_close promise.
#[cfg(target_pointer_width = "64")]
const _: () = assert!(size_of::<tendon_device>() == 24);

fn this_thread() -> ThreadId {
    std::thread::current().id()
}

/// The handle behind `device`, checked: not NULL, a device handle, of this
/// thread.
///
/// # Safety
/// `device` is NULL or a pointer tendon_device_open wrote.
unsafe fn owned<'a>(
    function: &str,
    device: *const tendon_device,
) -> Result<&'a tendon_device, Failure> {
    let d = unsafe { checked(function, device) }?;
    if d.owner != this_thread() {
        return Err(fail(
            function,
            TENDON_E_WRONG_THREAD,
            format_args!(
                "called from a thread other than the one that opened the link \
                 (iceoryx2 ports cannot move between threads)"
            ),
        ));
    }
    Ok(d)
}

/// The open link behind `device`, for this thread.
///
/// # Safety
/// As [`owned`]; the caller holds no other reference to the link.
unsafe fn open_link<'a>(
    function: &str,
    device: *const tendon_device,
) -> Result<&'a mut DeviceLink, Failure> {
    let d = unsafe { owned(function, device)? };
    // SAFETY: only the owning thread, checked above, reaches the link, and
    // one call at a time (C calls do not nest).
    match unsafe { &mut *d.link.get() } {
        Some(link) => Ok(link),
        None => Err(fail(
            function,
            TENDON_E_CLOSED,
            format_args!("the link was closed (tendon_device_close) before"),
        )),
    }
}

/// A call on the open link behind `device`: `body`, inside the boundary.
///
/// # Safety
/// As [`owned`].
unsafe fn on_link(
    function: &str,
    device: *const tendon_device,
    body: impl FnOnce(&mut DeviceLink) -> Result<(), Failure>,
) -> tendon_result {
    boundary(function, || body(unsafe { open_link(function, device) }?))
}

/// A call that answers through `out`: `*out` = what `read` takes from the
/// open link behind `device`. `out` is checked before `read` runs, so a
/// refused call takes no command.
///
/// # Safety
/// As [`owned`]; `out` is NULL or valid for writes of a `T`.
unsafe fn read_link<T>(
    function: &str,
    device: *const tendon_device,
    name: &str,
    out: *mut T,
    read: impl FnOnce(&mut DeviceLink) -> Result<T, Failure>,
) -> tendon_result {
    unsafe {
        on_link(function, device, |link| {
            check_out(function, name, out)?;
            let value = read(link)?;
            // SAFETY: not NULL; the caller's storage for a T.
            out.write_unaligned(value);
            Ok(())
        })
    }
}

fn ipc_failure(function: &str, e: impl std::fmt::Display) -> Failure {
    fail(function, TENDON_E_IPC, format_args!("{e}"))
}

/// A C string argument as UTF-8.
///
/// # Safety
/// `s` is NULL or a NUL-terminated string.
unsafe fn text<'a>(function: &str, name: &str, s: *const c_char) -> Result<&'a str, Failure> {
    if s.is_null() {
        return Err(null_argument(function, name));
    }
    // SAFETY: not NULL, NUL-terminated by the caller's contract.
    unsafe { CStr::from_ptr(s) }.to_str().map_err(|_| {
        fail(
            function,
            TENDON_E_ARGUMENT,
            format_args!("{name} is not UTF-8"),
        )
    })
}

/// The measurement behind `m`, checked against what tendond accepts.
///
/// # Safety
/// `m` is NULL or points to a tendon_measurement.
unsafe fn measurement(function: &str, m: *const Measurement) -> Result<Measurement, Failure> {
    if m.is_null() {
        return Err(null_argument(function, "measurement"));
    }
    // SAFETY: not NULL; the caller's tendon_measurement.
    let m = unsafe { m.read_unaligned() };
    m.check(&SampleLimits::default())
        .map_err(|e| fail(function, TENDON_E_ARGUMENT, format_args!("{e}")))?;
    Ok(m)
}

fn device_ns(function: &str, ns: u64) -> Result<u64, Failure> {
    if ns > MAX_DEVICE_NS {
        return Err(fail(
            function,
            TENDON_E_ARGUMENT,
            format_args!(
                "device_ns = {ns} is beyond {MAX_DEVICE_NS} (1e7 s, the protocol's largest time)"
            ),
        ));
    }
    Ok(ns)
}

/// The caller's config as device::LinkConfig.
///
/// # Safety
/// `config` points to at least `struct_size` readable bytes, the first two
/// fields being `struct_size` and `version`.
unsafe fn link_config(
    function: &str,
    config: *const tendon_device_config,
) -> Result<LinkConfig, Failure> {
    let c = unsafe { read_versioned(function, config) }?;
    c.to_link_config().map_err(|e| {
        fail(
            function,
            TENDON_E_ARGUMENT,
            format_args!("config->{} {}", e.field, e.rule),
        )
    })
}

fn open_failure(function: &str, instance: &str, e: OpenError) -> Failure {
    let code = match e {
        OpenError::Config(_)
        | OpenError::Name(_)
        | OpenError::NodeName(_)
        | OpenError::LinkConfig(_) => TENDON_E_ARGUMENT,
        _ => TENDON_E_IPC,
    };
    fail(function, code, format_args!("instance `{instance}`: {e}"))
}

/// Fills `*out` with the defaults of device::LinkConfig (1 kHz, a decision
/// tick every 10 samples, lost after 3 misses, a 50 ms ramp, the reference
/// actuator limits), with `struct_size` and `version` set.
///
/// # Safety
/// `out` is NULL or valid for writes of a tendon_device_config.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_config_default(
    out: *mut tendon_device_config,
) -> tendon_result {
    unsafe { fill_default::<LinkConfig, _>("tendon_device_config_default", out) }
}

/// Opens the link of `instance` (the tendond instance, e.g. "default") as
/// iceoryx2 node `node_name`, on the iceoryx2 root and prefix of the
/// environment (TENDON_IOX2_ROOT, TENDON_IOX2_PREFIX; as tendond reads
/// them). `config` NULL takes tendon_device_config_default's. On success
/// `*out` is the handle, else NULL. Use the handle only from this thread.
///
/// # Safety
/// `node_name` and `instance` are NULL or NUL-terminated strings; `config`
/// is NULL or a tendon_device_config whose `struct_size` bytes are readable;
/// `out` is NULL or valid for writes of a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_open(
    node_name: *const c_char,
    instance: *const c_char,
    config: *const tendon_device_config,
    out: *mut *mut tendon_device,
) -> tendon_result {
    const F: &str = "tendon_device_open";
    unsafe {
        new_handle(F, out, || {
            let node_name = text(F, "node_name", node_name)?;
            let instance = text(F, "instance", instance)?;
            let config = if config.is_null() {
                LinkConfig::default()
            } else {
                link_config(F, config)?
            };
            let link = DeviceLink::open(node_name, instance, &IpcOptions::from_env(), config)
                .map_err(|e| open_failure(F, instance, e))?;
            Ok(tendon_device {
                magic: DEVICE_MAGIC,
                owner: this_thread(),
                link: UnsafeCell::new(Some(Box::new(link))),
            })
        })
    }
}

/// Publishes `measurement` now, stamped on CLOCK_MONOTONIC, as a device
/// paced by its own clock does (every sample period). A measurement with a
/// field that is not finite or outside what tendond accepts is refused
/// (TENDON_E_ARGUMENT, the field named) and nothing is published.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `measurement` is NULL
/// or points to a tendon_measurement.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_publish(
    device: *mut tendon_device,
    measurement: *const Measurement,
) -> tendon_result {
    const F: &str = "tendon_device_publish";
    unsafe {
        on_link(F, device, |link| {
            let m = self::measurement(F, measurement)?;
            link.publish(&m).map(drop).map_err(|e| ipc_failure(F, e))
        })
    }
}

/// Publishes `measurement` as the sample at `device_ns` on the device's own
/// timeline (a simulation, a replay: sample n at n sample periods). A
/// decision sample first ends the previous tick at `device_ns`. tendond
/// judges nothing of such a sample by its wall clock, and the link does not
/// judge its commands' age: with tendon_device_wait_command after each
/// decision sample the commands are the same for the same samples, host
/// stalls or not. Refuses a measurement as tendon_device_publish does, and
/// `device_ns` beyond 1e16 (1e7 s).
///
/// # Safety
/// As tendon_device_publish.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_publish_at(
    device: *mut tendon_device,
    measurement: *const Measurement,
    device_ns: u64,
) -> tendon_result {
    const F: &str = "tendon_device_publish_at";
    unsafe {
        on_link(F, device, |link| {
            let m = self::measurement(F, measurement)?;
            let ns = self::device_ns(F, device_ns)?;
            link.publish_at(&m, ns)
                .map(drop)
                .map_err(|e| ipc_failure(F, e))
        })
    }
}

/// Waits at most `timeout_ms` for the command that answers the newest
/// decision tick. TENDON_OK once it is answered (also when the answer was
/// refused and zero applied); TENDON_E_TIMEOUT when no answer came in time
/// or no decision tick is open.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_wait_command(
    device: *mut tendon_device,
    timeout_ms: u32,
) -> tendon_result {
    const F: &str = "tendon_device_wait_command";
    unsafe {
        on_link(F, device, |link| {
            if link.core().watchdog().outstanding().is_none() {
                return Err(fail(
                    F,
                    TENDON_E_TIMEOUT,
                    format_args!("no decision tick is open (publish a decision sample first)"),
                ));
            }
            if link.wait_command(Duration::from_millis(u64::from(timeout_ms))) {
                Ok(())
            } else {
                Err(fail(
                    F,
                    TENDON_E_TIMEOUT,
                    format_args!("no answer to the open decision tick within {timeout_ms} ms"),
                ))
            }
        })
    }
}

/// `*force_n` = the actuator force to apply now: the held command, the ramp
/// to zero while the controller is lost, or zero before any controller.
/// Takes any new command and ends the open tick if its deadline has passed.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `force_n` is NULL or
/// valid for writes of a double.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_force_now(
    device: *mut tendon_device,
    force_n: *mut f64,
) -> tendon_result {
    unsafe {
        read_link(
            "tendon_device_force_now",
            device,
            "force_n",
            force_n,
            |link| Ok(link.force_now()),
        )
    }
}

/// `*force_n` = the actuator force at `device_ns` on the device's own
/// timeline (see tendon_device_publish_at).
///
/// # Safety
/// As tendon_device_force_now.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_force_at(
    device: *mut tendon_device,
    device_ns: u64,
    force_n: *mut f64,
) -> tendon_result {
    const F: &str = "tendon_device_force_at";
    unsafe {
        read_link(F, device, "force_n", force_n, |link| {
            Ok(link.force_at(self::device_ns(F, device_ns)?))
        })
    }
}

/// Takes the oldest event not yet collected ("first command", "lost",
/// "reached zero", "regained") into `*out`: TENDON_OK, or TENDON_E_EMPTY
/// when there is none (not a failure: tendon_last_error is not changed).
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `out` is NULL or
/// valid for writes of a tendon_event.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_next_event(
    device: *mut tendon_device,
    out: *mut tendon_event,
) -> tendon_result {
    unsafe {
        read_link("tendon_device_next_event", device, "out", out, |link| {
            let empty = Failure {
                code: TENDON_E_EMPTY,
            };
            link.next_event().map(tendon_event::from).ok_or(empty)
        })
    }
}

/// `*out` = what the link counted since it opened.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `out` is NULL or
/// valid for writes of a tendon_counters.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_counters(
    device: *const tendon_device,
    out: *mut tendon_counters,
) -> tendon_result {
    unsafe {
        read_link("tendon_device_counters", device, "out", out, |link| {
            Ok(tendon_counters::from(*link.counters()))
        })
    }
}

/// `*out` = the device's view of its controller.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `out` is NULL or
/// valid for writes of a tendon_link_status.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_status(
    device: *const tendon_device,
    out: *mut tendon_link_status,
) -> tendon_result {
    unsafe {
        read_link("tendon_device_status", device, "out", out, |link| {
            Ok(tendon_link_status::from(link.status()))
        })
    }
}

/// Closes the link (its iceoryx2 node and ports), from the thread that
/// opened it. NULL is allowed (TENDON_OK). The handle stays refused from
/// then on (TENDON_E_CLOSED), a second close included; its 24 bytes are
/// never freed, so a stale handle is never a use after free.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_close(device: *mut tendon_device) -> tendon_result {
    const F: &str = "tendon_device_close";
    boundary(F, || unsafe {
        if device.is_null() {
            return Ok(());
        }
        let d = owned(F, device)?;
        match (*d.link.get()).take() {
            Some(link) => {
                drop(link);
                Ok(())
            }
            None => Err(fail(
                F,
                TENDON_E_CLOSED,
                format_args!("the link was closed (tendon_device_close) before"),
            )),
        }
    })
}

/// `*present` = whether a controller is there: someone publishes commands
/// on the instance and subscribes to its samples. A driver that must not
/// lose its first samples (a replay) waits for it after opening.
///
/// # Safety
/// `device` is NULL or a handle of tendon_device_open; `present` is NULL or
/// valid for writes of a bool.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_device_controller_present(
    device: *const tendon_device,
    present: *mut bool,
) -> tendon_result {
    unsafe {
        read_link(
            "tendon_device_controller_present",
            device,
            "present",
            present,
            |link| Ok(link.controller_present()),
        )
    }
}

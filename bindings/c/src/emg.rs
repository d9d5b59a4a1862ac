//! `tendon_emg_envelope`: device::emg::Envelope for C, raw EMG to the
//! sample's `excitation` (spec DEVICE.md, "The envelope").
//!
//! An envelope may be handed from thread to thread, but is used by one at a
//! time: a call while another thread is inside one on the same envelope is
//! refused (`TENDON_E_BUSY`), never a data race. Freeing keeps a tombstone,
//! as tendon_device_close does, so a freed envelope is refused
//! (`TENDON_E_CLOSED`).

use crate::error::{
    Failure, TENDON_E_ARGUMENT, TENDON_E_BUSY, TENDON_E_CLOSED, boundary, fail, tendon_result,
};
use crate::handle::{checked, handle, new_handle};
use crate::out_ptr::{check_out, fill_default};
use crate::types::tendon_emg_settings;
use crate::versioned::read_versioned;
use device::emg::{Envelope, EnvelopeSettings};
use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, Ordering};

/// A call on an envelope that tendon_emg_envelope_free ended.
fn freed(function: &str) -> Failure {
    fail(
        function,
        TENDON_E_CLOSED,
        format_args!("the envelope was freed before"),
    )
}

/// "tendonEM": tells an envelope handle from any other pointer.
const ENVELOPE_MAGIC: u64 = u64::from_le_bytes(*b"tendonEM");

/// The EMG envelope of one channel for C; opaque. Created by
/// tendon_emg_envelope_new, ended by tendon_emg_envelope_free.
pub struct tendon_emg_envelope {
    magic: u64,
    busy: AtomicBool,
    /// Only touched while `busy` is held; `None` once freed.
    envelope: UnsafeCell<Option<Box<Envelope>>>,
}

handle!(tendon_emg_envelope, ENVELOPE_MAGIC, "envelope");

/// Holds `busy` for one call, and gives it back however the call ends.
struct InUse<'a>(&'a AtomicBool);

impl Drop for InUse<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

/// The envelope behind `handle`, held for this call.
///
/// # Safety
/// `handle` is NULL or a pointer tendon_emg_envelope_new wrote.
unsafe fn held<'a>(
    function: &str,
    handle: *mut tendon_emg_envelope,
) -> Result<(InUse<'a>, &'a mut Option<Box<Envelope>>), Failure> {
    let h = unsafe { checked(function, handle) }?;
    if h.busy.swap(true, Ordering::Acquire) {
        return Err(fail(
            function,
            TENDON_E_BUSY,
            format_args!("the envelope is in use by another thread at this moment"),
        ));
    }
    let guard = InUse(&h.busy);
    // SAFETY: `busy` is held, so no other call reaches the envelope.
    Ok((guard, unsafe { &mut *h.envelope.get() }))
}

/// A call on the envelope behind `handle`, not yet freed: `body`, inside
/// the boundary, with the envelope held.
///
/// # Safety
/// As [`held`].
unsafe fn on_envelope(
    function: &str,
    handle: *mut tendon_emg_envelope,
    body: impl FnOnce(&mut Envelope) -> Result<(), Failure>,
) -> tendon_result {
    boundary(function, || {
        let (_in_use, slot) = unsafe { held(function, handle) }?;
        body(slot.as_deref_mut().ok_or_else(|| freed(function))?)
    })
}

/// Fills `*out` with DEVICE.md's chain (high-pass 20 Hz, low-pass 6 Hz,
/// mvc 0.798 mV), with `struct_size` and `version` set.
///
/// # Safety
/// `out` is NULL or valid for writes of a tendon_emg_settings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_emg_settings_default(
    out: *mut tendon_emg_settings,
) -> tendon_result {
    unsafe { fill_default::<EnvelopeSettings, _>("tendon_emg_settings_default", out) }
}

/// The caller's settings, read only as far as its `struct_size` says.
///
/// # Safety
/// `s` points to at least `struct_size` readable bytes.
unsafe fn settings(
    function: &str,
    s: *const tendon_emg_settings,
) -> Result<EnvelopeSettings, Failure> {
    let s = unsafe { read_versioned(function, s) }?;
    Ok(EnvelopeSettings::from(s))
}

/// A new envelope for raw EMG at `sample_rate_hz`, from a zero state.
/// `settings` NULL takes DEVICE.md's chain. Refuses (TENDON_E_ARGUMENT,
/// naming it) a rate that is not finite and > 0, a cut-off outside
/// (0, sample_rate_hz / 2), an mvc_mv that is not finite and > 0. On
/// success `*out` is the handle, else NULL.
///
/// # Safety
/// `settings` is NULL or a tendon_emg_settings whose `struct_size` bytes are
/// readable; `out` is NULL or valid for writes of a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_emg_envelope_new(
    sample_rate_hz: f64,
    settings: *const tendon_emg_settings,
    out: *mut *mut tendon_emg_envelope,
) -> tendon_result {
    const F: &str = "tendon_emg_envelope_new";
    unsafe {
        new_handle(F, out, || {
            let settings = if settings.is_null() {
                EnvelopeSettings::default()
            } else {
                self::settings(F, settings)?
            };
            let envelope = Envelope::new(sample_rate_hz, settings)
                .map_err(|e| fail(F, TENDON_E_ARGUMENT, format_args!("{e}")))?;
            Ok(tendon_emg_envelope {
                magic: ENVELOPE_MAGIC,
                busy: AtomicBool::new(false),
                envelope: UnsafeCell::new(Some(Box::new(envelope))),
            })
        })
    }
}

/// Filters one raw sample `raw_mv`; `*envelope_out` = the normalised
/// envelope in [0, 1]. A sample that is not finite or beyond ±1e6 mV is no
/// EMG: it is refused (TENDON_E_ARGUMENT), the state is left as it was and
/// `*envelope_out` is not written.
///
/// # Safety
/// `envelope` is NULL or a handle of tendon_emg_envelope_new; `envelope_out`
/// is NULL or valid for writes of a double.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_emg_envelope_push(
    envelope: *mut tendon_emg_envelope,
    raw_mv: f64,
    envelope_out: *mut f64,
) -> tendon_result {
    const F: &str = "tendon_emg_envelope_push";
    unsafe {
        on_envelope(F, envelope, |e| {
            check_out(F, "envelope_out", envelope_out)?;
            let v = e
                .try_push(raw_mv)
                .map_err(|err| fail(F, TENDON_E_ARGUMENT, format_args!("{err}")))?;
            // SAFETY: not NULL; the caller's storage for a double.
            envelope_out.write_unaligned(v);
            Ok(())
        })
    }
}

/// Back to the zero state of tendon_emg_envelope_new (a new session).
///
/// # Safety
/// `envelope` is NULL or a handle of tendon_emg_envelope_new.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_emg_envelope_reset(
    envelope: *mut tendon_emg_envelope,
) -> tendon_result {
    unsafe {
        on_envelope("tendon_emg_envelope_reset", envelope, |e| {
            e.reset();
            Ok(())
        })
    }
}

/// Frees the envelope; NULL is allowed (TENDON_OK). Its handle stays
/// refused from then on (TENDON_E_CLOSED), a second free included; the
/// handle's few bytes are never freed.
///
/// # Safety
/// `envelope` is NULL or a handle of tendon_emg_envelope_new.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tendon_emg_envelope_free(
    envelope: *mut tendon_emg_envelope,
) -> tendon_result {
    const F: &str = "tendon_emg_envelope_free";
    boundary(F, || unsafe {
        if envelope.is_null() {
            return Ok(());
        }
        let (_in_use, slot) = held(F, envelope)?;
        drop(slot.take().ok_or_else(|| freed(F))?);
        Ok(())
    })
}

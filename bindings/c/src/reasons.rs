//! The labels of the counters' "by reason" arrays, for C.

use std::ffi::c_char;

/// device::REJECT_REASONS, NUL-terminated (the test below keeps them equal).
const REJECT: [&[u8]; device::REJECT_REASONS.len()] = [
    b"wrong-version\0",
    b"not-finite\0",
    b"force-out-of-limits\0",
    b"unknown-status\0",
    b"other-session\0",
    b"answers-unsent-sample\0",
    b"stale\0",
    b"from-the-future\0",
];

/// device::PUBLISHER_REFUSAL_REASONS, NUL-terminated.
const PUBLISHER: [&[u8]; device::PUBLISHER_REFUSAL_REASONS.len()] =
    [b"unidentified\0", b"uid\0", b"executable\0", b"node-name\0"];

/// The label of `tendon_counters::rejected_by_reason[index]`
/// ("wrong-version", "stale", ...); NULL when `index` >= TENDON_REJECT_REASONS.
#[unsafe(no_mangle)]
pub extern "C" fn tendon_reject_reason_name(index: usize) -> *const c_char {
    REJECT
        .get(index)
        .map_or(std::ptr::null(), |s| s.as_ptr().cast())
}

/// The label of `tendon_counters::publishers_refused_by_reason[index]`
/// ("uid", ...); NULL when `index` >= TENDON_PUBLISHER_REFUSAL_REASONS.
#[unsafe(no_mangle)]
pub extern "C" fn tendon_publisher_refusal_reason_name(index: usize) -> *const c_char {
    PUBLISHER
        .get(index)
        .map_or(std::ptr::null(), |s| s.as_ptr().cast())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_labels_are_the_device_crates() {
        let strip = |s: &[u8]| std::str::from_utf8(&s[..s.len() - 1]).unwrap().to_owned();
        let reject: Vec<String> = REJECT.iter().map(|s| strip(s)).collect();
        assert_eq!(reject, device::REJECT_REASONS);
        let publisher: Vec<String> = PUBLISHER.iter().map(|s| strip(s)).collect();
        assert_eq!(publisher, device::PUBLISHER_REFUSAL_REASONS);
        assert!(tendon_reject_reason_name(REJECT.len()).is_null());
    }
}

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    // An MCAP session as tendon-replay and the calibration read it.
    recording::fuzzing::check_session(data);
});

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    // The readers take text; other bytes are refused before them.
    if let Ok(text) = std::str::from_utf8(data) {
        calibration::fuzzing::check_trace(text);
    }
});

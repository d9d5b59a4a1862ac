#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    // An OpenSim Storage file as the reader takes it, then its join onto
    // the 1 kHz clock. The reader takes text; other bytes are refused
    // before it.
    if let Ok(text) = std::str::from_utf8(data) {
        recording::fuzzing::check_storage(text);
    }
});

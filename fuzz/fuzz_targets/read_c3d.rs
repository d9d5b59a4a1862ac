#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    // A C3D file as tendon-replay and the calibration read it: the layout
    // check, then c3dio.
    recording::fuzzing::check_c3d(data);
});

//! A C3D file through the one reader: its channels and markers joined on
//! the 1 kHz clock, units converted to the fields', and the excitation made
//! from its raw EMG by the device's envelope chain.

use std::path::{Path, PathBuf};

use emg_envelope::{Envelope, EnvelopeSettings};
use recording::{EmgColumn, Mapping, read_recordings};

/// tests/data/small_c3d.py: HEEL z = 10·i mm at 1 kHz; EMG_SOL 0.001·j V
/// and FORCE 1000 + j N at 2 kHz, for 5 frames.
fn small() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.c3d")
}

fn options(columns: &[&str]) -> Vec<String> {
    columns.iter().map(|c| (*c).to_owned()).collect()
}

const COLUMNS: [&str; 3] = [
    "tendon_force_n=FORCE",
    "mtu_length_m=HEEL_z",
    "applied_actuator_force_n=FORCE",
];

#[test]
fn a_c3d_file_joins_its_channels_and_markers_and_envelopes_its_emg() {
    let emg = EmgColumn {
        name: "EMG_SOL".to_owned(),
        mvc_mv: 0.8,
    };
    let path = small();
    let trace = read_recordings(&[&path], &Mapping::device(), &options(&COLUMNS), Some(&emg))
        .unwrap_or_else(|e| panic!("{e}"));
    // Both clocks span 0..4 ms (the markers end there, the channels at 4.5).
    assert_eq!(trace.rows.len(), 5);
    let mut chain = Envelope::new(
        2000.0,
        EnvelopeSettings {
            mvc_mv: 0.8,
            ..EnvelopeSettings::default()
        },
    )
    .unwrap();
    let envelope: Vec<f64> = (0..10)
        .map(|j| chain.push(f64::from((0.001 * j as f64) as f32) * 1e3))
        .collect();
    for (n, row) in trace.rows.iter().enumerate() {
        let m = &row.measurement;
        assert!((m.time_s - n as f64 * 1e-3).abs() < 1e-12);
        assert!(
            (m.tendon_force_n - (1000.0 + 2.0 * n as f64)).abs() < 1e-9,
            "{m:?}"
        );
        assert!((m.mtu_length_m - 0.01 * n as f64).abs() < 1e-9, "{m:?}");
        // The velocity is the central difference of the length: 10 m/s.
        assert!((m.mtu_velocity_mps - 10.0).abs() < 1e-6, "{m:?}");
        // The 2 kHz envelope at t_n (its time and t_n may differ by an ulp).
        assert!(
            (m.excitation - envelope[2 * n]).abs() < 1e-12,
            "{n}: {m:?} {envelope:?}"
        );
    }
}

#[test]
fn a_channel_in_another_quantity_s_unit_or_a_missing_emg_channel_is_refused() {
    let path = small();
    let read = |columns: &[&str], emg: Option<&EmgColumn>| {
        read_recordings(&[&path], &Mapping::device(), &options(columns), emg)
            .unwrap_err()
            .to_string()
    };
    let e = read(
        &[
            "tendon_force_n=FORCE",
            "mtu_length_m=FORCE",
            "applied_actuator_force_n=FORCE",
        ],
        None,
    );
    assert!(e.contains("column `FORCE` of"), "{e}");
    assert!(
        e.contains("is in `N`, which is no unit of mtu_length_m"),
        "{e}"
    );
    let e = read(
        &[
            "tendon_force_n=FORCE",
            "mtu_length_m=HEEL_z",
            "applied_actuator_force_n=FORCE",
            "measured_excitation=EMG_SOL",
        ],
        None,
    );
    assert!(
        e.contains("is in `V`, which is no unit of measured_excitation"),
        "{e}"
    );
    let gone = EmgColumn {
        name: "EMG_TA".to_owned(),
        mvc_mv: 0.8,
    };
    let e = read(&COLUMNS, Some(&gone));
    assert!(e.contains("--emg-column: no EMG channel `EMG_TA`"), "{e}");
    let emg = EmgColumn {
        name: "EMG_SOL".to_owned(),
        mvc_mv: 0.8,
    };
    let mut both = COLUMNS.to_vec();
    both.push("excitation=FORCE");
    let e = read(&both, Some(&emg));
    assert!(e.contains("made from --emg-column"), "{e}");
    let e = read(
        &COLUMNS,
        Some(&EmgColumn {
            name: "FORCE".to_owned(),
            mvc_mv: 0.8,
        }),
    );
    assert!(e.contains("EMG channel `FORCE` is in `N`"), "{e}");
}

#[test]
fn a_value_that_is_no_number_is_refused_with_its_file_frame_and_column() {
    // Frame 3's HEEL z: the data starts at block 4, frames are 32 bytes
    // (a float32 marker of 16 bytes, then 2 × 2 float32 samples).
    let mut bytes = std::fs::read(small()).unwrap();
    let z = 1536 + 2 * 32 + 8;
    bytes[z..z + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let dir = std::env::temp_dir().join(format!("recording-c3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("lost.c3d");
    std::fs::write(&path, bytes).unwrap();
    let emg = EmgColumn {
        name: "EMG_SOL".to_owned(),
        mvc_mv: 0.8,
    };
    let e = read_recordings(&[&path], &Mapping::device(), &options(&COLUMNS), Some(&emg))
        .unwrap_err()
        .to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        e.contains("lost.c3d (points): row 3: column `HEEL_z` (mtu_length_m) is not a finite number at t = 0.002 s"),
        "{e}"
    );
}

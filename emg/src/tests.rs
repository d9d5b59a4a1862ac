use super::*;

/// `scipy.signal.butter(4, hp, 'highpass', fs=fs, output='sos')` and
/// `butter(2, lp, 'lowpass', ...)` (SciPy 1.17.1), rows as b0, b1, b2, a1, a2.
#[allow(clippy::type_complexity)]
const SCIPY: [((f64, f64, f64), [[f64; 5]; 2], [f64; 5]); 3] = [
    (
        (1000.0, 20.0, 6.0),
        [
            [
                0.848475295524359,
                -1.696950591048718,
                0.848475295524359,
                -1.778313488139435,
                0.7924474718329468,
            ],
            [1.0, -2.0, 1.0, -1.8934156010225003, 0.9084644129492953],
        ],
        [
            0.00034604133763910385,
            0.0006920826752782077,
            0.00034604133763910385,
            -1.9466975407561833,
            0.9480817061067397,
        ],
    ),
    (
        (2000.0, 20.0, 6.0),
        [
            [
                0.9211709934999417,
                -1.8423419869998834,
                0.9211709934999417,
                -1.8866095826215064,
                0.8903397362840242,
            ],
            [1.0, -2.0, 1.0, -1.9492159580258417, 0.9530698953278909],
        ],
        [
            8.765554875401463e-05,
            0.00017531109750802925,
            8.765554875401463e-05,
            -1.9733442497812987,
            0.9736948719763148,
        ],
    ),
    (
        (4000.0, 35.0, 3.5),
        [
            [
                0.9306773239479453,
                -1.8613546478958907,
                0.9306773239479453,
                -1.9004951015063838,
                0.9033709094660679,
            ],
            [1.0, -2.0, 1.0, -1.9558495664134816, 0.9588091361311718],
        ],
        [
            7.5271350763693115e-06,
            1.5054270152738623e-05,
            7.5271350763693115e-06,
            -1.9922249937983012,
            0.9922551023386067,
        ],
    ),
];

fn envelope(fs: f64, hp: f64, lp: f64) -> Envelope {
    Envelope::new(
        fs,
        EnvelopeSettings {
            high_pass_hz: hp,
            low_pass_hz: lp,
            mvc_mv: 0.798,
        },
    )
    .unwrap()
}

#[test]
fn sections_are_scipys_butter() {
    for ((fs, hp, lp), hp_rows, lp_row) in SCIPY {
        let e = envelope(fs, hp, lp);
        let got = e
            .high_pass_sections()
            .into_iter()
            .chain(e.low_pass_sections());
        let want = hp_rows.into_iter().chain([lp_row]);
        for (g, w) in got.zip(want) {
            for (a, b) in g.iter().zip(w) {
                assert!(
                    (a - b).abs() <= 1e-12,
                    "fs {fs}: {g:?} against SciPy's {w:?}"
                );
            }
        }
    }
}

/// |H(e^{iω})| of a cascade at `f_hz`.
fn gain(rows: &[[f64; 5]], f_hz: f64, fs: f64) -> f64 {
    let w = 2.0 * PI * f_hz / fs;
    let z1 = Complex::new(w.cos(), -w.sin()); // e^{-iω}
    let z2 = z1.mul(z1);
    rows.iter()
        .map(|&[b0, b1, b2, a1, a2]| {
            let one = Complex::new(1.0, 0.0);
            let num = Complex::new(b0, 0.0).add(z1.scale(b1)).add(z2.scale(b2));
            let den = one.add(z1.scale(a1)).add(z2.scale(a2));
            num.div(den).abs()
        })
        .product()
}

#[test]
fn response_is_minus_3_db_at_each_cut_off_and_flat_in_the_pass_band() {
    for (fs, hp, lp) in [
        (1000.0, 20.0, 6.0),
        (2000.0, 20.0, 6.0),
        (4000.0, 35.0, 3.5),
    ] {
        let e = envelope(fs, hp, lp);
        let (h, l) = (e.high_pass_sections(), e.low_pass_sections());
        let half_power = std::f64::consts::FRAC_1_SQRT_2;
        assert!((gain(&h, hp, fs) - half_power).abs() < 1e-12);
        assert!((gain(&l, lp, fs) - half_power).abs() < 1e-12);
        assert!((gain(&l, 0.0, fs) - 1.0).abs() < 1e-12, "low-pass DC gain");
        assert!(
            (gain(&h, fs / 2.0, fs) - 1.0).abs() < 1e-12,
            "high-pass Nyquist gain"
        );
        assert!(gain(&h, 0.0, fs) < 1e-12, "the high-pass blocks DC");
        assert!(
            gain(&l, fs / 2.0, fs) < 1e-12,
            "the low-pass zero at Nyquist"
        );
        // Butterworth: order 4 falls 24 dB per octave, order 2 12 dB.
        let h_octave_down = gain(&h, hp / 2.0, fs);
        assert!(
            (h_octave_down - 1.0 / 257f64.sqrt()).abs() < 2e-3,
            "{h_octave_down}"
        );
    }
}

#[test]
fn a_sine_at_the_high_pass_cut_off_leaves_the_filter_at_half_power() {
    let fs = 2000.0;
    let mut e = envelope(fs, 20.0, 6.0);
    let mut peak = 0.0f64;
    for j in 0..40_000 {
        let mut x = (2.0 * PI * 20.0 * j as f64 / fs).sin();
        for s in &mut e.high_pass {
            x = s.step(x);
        }
        if j >= 20_000 {
            peak = peak.max(x.abs());
        }
    }
    assert!(
        (peak - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-4,
        "{peak}"
    );
}

#[test]
fn the_chain_matches_scipys_on_a_raw_emg() {
    // emg_reference.py: raw EMG at 2 kHz and SciPy's butter/sosfilt chain.
    let csv = include_str!("../tests/data/emg-2khz.csv");
    let mut e = Envelope::new(2000.0, EnvelopeSettings::default()).unwrap();
    let mut rows = 0;
    let mut worst = 0.0f64;
    for line in csv.lines().skip(1) {
        let (raw, want) = line.split_once(',').unwrap();
        let (raw, want): (f64, f64) = (raw.parse().unwrap(), want.parse().unwrap());
        let got = e.push(raw);
        worst = worst.max((got - want).abs());
        rows += 1;
    }
    assert_eq!(rows, 4000);
    assert!(worst <= 1e-9, "largest difference from SciPy {worst:e}");
    assert_eq!(e.rejected_samples(), 0);
}

#[test]
fn settings_outside_the_design_are_refused_by_name() {
    let d = EnvelopeSettings::default();
    for fs in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert!(matches!(
            Envelope::new(fs, d),
            Err(EnvelopeError::SampleRate(_))
        ));
    }
    let field_of = |s: EnvelopeSettings| match Envelope::new(1000.0, s) {
        Err(EnvelopeError::CutOff { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    for hz in [0.0, -5.0, 500.0, 501.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            field_of(EnvelopeSettings {
                high_pass_hz: hz,
                ..d
            }),
            "high_pass_hz"
        );
        assert_eq!(
            field_of(EnvelopeSettings {
                low_pass_hz: hz,
                ..d
            }),
            "low_pass_hz"
        );
    }
    for mvc in [0.0, -0.5, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Envelope::new(1000.0, EnvelopeSettings { mvc_mv: mvc, ..d }),
            Err(EnvelopeError::Mvc(_))
        ));
    }
    assert!(
        Envelope::new(
            1000.0,
            EnvelopeSettings {
                high_pass_hz: 499.0,
                ..d
            }
        )
        .is_ok()
    );
}

#[test]
fn a_sample_that_is_no_emg_never_poisons_the_state() {
    let mut clean = Envelope::new(2000.0, EnvelopeSettings::default()).unwrap();
    let mut e = clean.clone();
    for j in 0..500 {
        let raw = (j as f64 * 0.37).sin();
        clean.push(raw);
        e.push(raw);
    }
    let before = e.clone();
    for bad in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1.0e300,
        -2.0 * MAX_RAW_MV,
    ] {
        assert!(matches!(e.try_push(bad), Err(EnvelopeError::RawSample(_))));
        assert_eq!(e, before, "try_push leaves the state as it was");
    }
    // push filters a zero in its place and counts it.
    for bad in [f64::NAN, f64::INFINITY, 1.0e300] {
        let got = e.push(bad);
        let want = clean.push(0.0);
        assert_eq!(got, want);
    }
    assert_eq!(e.rejected_samples(), 3);
    for j in 0..2000 {
        let raw = (j as f64 * 0.37).cos();
        let got = e.push(raw);
        assert_eq!(got, clean.push(raw));
        assert!((0.0..=1.0).contains(&got));
    }
    // The largest accepted sample, every time, stays finite and in [0, 1].
    for j in 0..20_000 {
        let raw = if j % 2 == 0 { MAX_RAW_MV } else { -MAX_RAW_MV };
        let got = e.try_push(raw).unwrap();
        assert!((0.0..=1.0).contains(&got));
    }
    assert!(
        e.high_pass
            .iter()
            .chain(&e.low_pass)
            .all(|s| s.state.iter().all(|v| v.is_finite()))
    );
}

#[test]
fn reset_starts_over_from_the_zero_state() {
    let fresh = Envelope::new(1000.0, EnvelopeSettings::default()).unwrap();
    let mut e = fresh.clone();
    for j in 0..300 {
        e.push((j as f64).sin() * 2.0);
    }
    e.push(f64::NAN);
    e.reset();
    assert_eq!(e, fresh);
}

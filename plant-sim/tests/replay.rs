//! A trace replayed through a second, independent implementation of the
//! plant gives the trace's own tendon force.
//!
//! The plant below is a direct transcription of spec/MODEL.md (curves,
//! geometry, eq. 5 and 6b, activation, RK4) and calls nothing of `model`'s
//! dynamics. It is driven only by the trace's `excitation` (the true u) and
//! `actuator_force_n` columns, from its own static equilibrium; if the plant
//! were driven by anything else (the measured envelope, another force), the
//! replay would drift away from the recorded tendon force.

mod common;

use common::{A_T, EPS_TOE, F0, G, K_T, L_TS, MASS_KG, R};
use std::path::Path;
use testkit::{Scratch, assert_success, words};

const L_OPT: f64 = 0.0546;
const V_MAX: f64 = 10.0 * L_OPT;
const K1: f64 = 2.2;
const K2: f64 = 1.0;
const B: f64 = 0.1;
const TAU_ACT: f64 = 0.091;
const TAU_DEACT: f64 = 0.015;
const K_PE: f64 = 3.4;
const E0: f64 = 0.48;
const FL: [[f64; 4]; 3] = [
    [
        0.8150671134243542,
        1.055033428970575,
        0.162384573599574,
        0.063303448465465,
    ],
    [
        0.433004984392647,
        0.716775413397760,
        -0.029947116970696,
        0.200356847296188,
    ],
    [0.1, 1.0, 0.353553390593274, 0.0],
];

fn width_m() -> f64 {
    L_OPT * 20.84f64.to_radians().sin()
}

fn f_l(l: f64) -> f64 {
    FL.iter()
        .map(|[b1, b2, b3, b4]| b1 * (-0.5 * (l - b2).powi(2) / (b3 + b4 * l).powi(2)).exp())
        .sum()
}

fn f_pe(l: f64) -> f64 {
    if l > 1.0 {
        ((K_PE * (l - 1.0) / E0).exp() - 1.0) / (K_PE.exp() - 1.0)
    } else {
        0.0
    }
}

fn f_t(eps: f64) -> f64 {
    let f_toe = A_T * ((K_T * EPS_TOE).exp() - 1.0);
    let k_lin = A_T * K_T * (K_T * EPS_TOE).exp();
    if eps <= 0.0 {
        0.0
    } else if eps < EPS_TOE {
        A_T * ((K_T * eps).exp() - 1.0)
    } else {
        f_toe + k_lin * (eps - EPS_TOE)
    }
}

/// [a, L_M, L_MT, L̇_MT].
type State = [f64; 4];

fn tendon_force_n(s: &State) -> f64 {
    let x = (s[1] * s[1] - width_m().powi(2)).sqrt();
    F0 * f_t((s[2] - x) / L_TS - 1.0)
}

fn derivative(s: &State, u: f64, f_ac: f64, mass_kg: f64) -> State {
    let [a, lm, _, vmt] = *s;
    let l = lm / L_OPT;
    let cos_alpha = (lm * lm - width_m().powi(2)).sqrt() / lm;
    let ft = tendon_force_n(s);
    let v_m = V_MAX * (ft / cos_alpha - F0 * f_pe(l) - K2 * a * F0 * f_l(l))
        / (F0 * (K1 * a * f_l(l) + B));
    let tau = if u > a {
        TAU_ACT * (0.5 + 1.5 * a)
    } else {
        TAU_DEACT / (0.5 + 1.5 * a)
    };
    [
        (u - a) / tau,
        v_m,
        vmt,
        -(R * R / mass_kg) * (ft + f_ac) + G * R,
    ]
}

fn rk4(s: &State, u: f64, f_ac: f64, mass_kg: f64, dt: f64) -> State {
    let add = |s: &State, k: &State, h: f64| -> State {
        [
            s[0] + h * k[0],
            s[1] + h * k[1],
            s[2] + h * k[2],
            s[3] + h * k[3],
        ]
    };
    let k1 = derivative(s, u, f_ac, mass_kg);
    let k2 = derivative(&add(s, &k1, dt / 2.0), u, f_ac, mass_kg);
    let k3 = derivative(&add(s, &k2, dt / 2.0), u, f_ac, mass_kg);
    let k4 = derivative(&add(s, &k3, dt), u, f_ac, mass_kg);
    let mut next = *s;
    for i in 0..4 {
        next[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    next
}

/// The static equilibrium at zero activation: the passive fibre carries m·g/r.
fn static_equilibrium(mass_kg: f64) -> State {
    let load_n = mass_kg * G / R;
    let carried = |lm: f64| F0 * f_pe(lm / L_OPT) * (lm * lm - width_m().powi(2)).sqrt() / lm;
    let (mut lo, mut hi) = (L_OPT, 2.0 * L_OPT);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if carried(mid) < load_n {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let lm = 0.5 * (lo + hi);
    let f = load_n / F0;
    let f_toe = A_T * ((K_T * EPS_TOE).exp() - 1.0);
    let eps = if f < f_toe {
        (1.0 + f / A_T).ln() / K_T
    } else {
        EPS_TOE + (f - f_toe) / (A_T * K_T * (K_T * EPS_TOE).exp())
    };
    let x = (lm * lm - width_m().powi(2)).sqrt();
    [0.0, lm, x + L_TS * (1.0 + eps), 0.0]
}

struct Row {
    t_s: f64,
    excitation: f64,
    tendon_force_n: f64,
    actuator_force_n: f64,
}

fn read_trace(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let header = testkit::trace::csv_header(&text);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, u, f, ac) = (
        col("t_s"),
        col("excitation"),
        col("tendon_force_n"),
        col("actuator_force_n"),
    );
    testkit::trace::csv_rows(&text)
        .iter()
        .map(|v| Row {
            t_s: v[t],
            excitation: v[u],
            tendon_force_n: v[f],
            actuator_force_n: v[ac],
        })
        .collect()
}

/// Replays every step of the trace and returns the largest difference of
/// tendon force, and the largest force seen.
fn replay(rows: &[Row], mass_kg: f64, dt_s: f64) -> (f64, f64) {
    let mut state = static_equilibrium(mass_kg);
    let (mut worst_n, mut largest_n) = (0.0f64, 0.0f64);
    for (k, row) in rows.iter().enumerate() {
        assert!(
            (row.t_s - k as f64 * dt_s).abs() < 1e-5,
            "every step traced"
        );
        worst_n = worst_n.max((tendon_force_n(&state) - row.tendon_force_n).abs());
        largest_n = largest_n.max(row.tendon_force_n);
        state = rk4(&state, row.excitation, row.actuator_force_n, mass_kg, dt_s);
    }
    (worst_n, largest_n)
}

/// `plant-sim simulate --json --trace <file> EXTRA` (one string), its trace.
fn simulate_trace(name: &str, extra: &str) -> Vec<Row> {
    let dir = Scratch::new("plant-sim-replay", name);
    let trace = dir.path("trace.csv");
    let args = [
        &["simulate", "--json", "--trace", &trace][..],
        &words(extra),
    ]
    .concat();
    assert_success(&testkit::run(env!("CARGO_BIN_EXE_plant-sim"), &args));
    read_trace(Path::new(&trace))
}

#[test]
fn an_open_loop_trace_replays_through_the_transcribed_plant() {
    let rows = simulate_trace("open", "--amplitude 1 --period 0.4 --hops 3");
    let (worst_n, largest_n) = replay(&rows, MASS_KG, 0.00025);
    assert!(largest_n > 3000.0);
    assert!(worst_n < 0.5, "replay differs by {worst_n} N");
}

#[test]
fn a_controlled_varying_person_replays_from_excitation_and_actuator_columns() {
    let rows = simulate_trace(
        "nmpc",
        "--amplitude 1 --period 0.4 --hops 5 --controller nmpc --mass 42 \
         --amplitude-cv 0.1 --period-cv 0.05 --emg-noise 0.05 --emg-delay-ms 20 \
         --start-s 0.3 --seed 7",
    );
    assert!(rows.iter().any(|r| r.actuator_force_n > 10.0), "assisted");
    let (worst_n, _) = replay(&rows, 42.0, 0.00025);
    assert!(worst_n < 0.5, "replay differs by {worst_n} N");
}

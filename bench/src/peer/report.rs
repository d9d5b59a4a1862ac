//! Per-state table and summary of the comparison: costs of every solver's
//! controls under the one scoring rollout, gaps, solve times and ratios.

use super::problem::{OurResults, PeerResults, PeerSolution, ProblemSet};
use super::score::{Score, score};
use model::{Model, Params};
use std::fmt::Write as _;

/// One state of the comparison.
#[derive(Debug, Clone)]
pub struct Row {
    pub id: usize,
    pub amplitude: f64,
    pub period_s: f64,
    pub t_s: f64,
    pub steps: usize,
    pub ours1: Score,
    pub ours2: Score,
    /// IPOPT from its own guess and from our warm start (None when it failed).
    pub ipopt: Option<Score>,
    pub ipopt_ws: Option<Score>,
    /// The lower of the two IPOPT costs: the reference optimum.
    pub reference: f64,
    pub gap1_pct: f64,
    pub gap2_pct: f64,
    pub ours1_us: f64,
    pub ours2_us: f64,
    /// IPOPT's own wall time (t_wall_total) and the Python call's, µs.
    pub ipopt_us: f64,
    pub ipopt_call_us: f64,
    /// IPOPT's CPU time (t_proc_total), which leaves out the time the shared
    /// machine took the core away during its longer solves, µs.
    pub ipopt_proc_us: f64,
    pub ipopt_ws_us: f64,
    pub ipopt_iterations: u64,
    pub ipopt_ws_iterations: u64,
    /// ipopt_us / ours1_us and ipopt_us / ours2_us.
    pub ratio1: f64,
    pub ratio2: f64,
    pub ours1_ip_iterations: u32,
    /// Whether the reference optimum assists at all (some F_ac above 1 N):
    /// where it does not, the tracking target is out of reach and every
    /// solver answers zero at the same cost.
    pub reference_assists: bool,
}

/// Why a report cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("the peer's results have no run `{0}`")]
    MissingRun(&'static str),
    #[error("the peer solved {peer} instances of run `{run}`, the export has {ours}")]
    Count {
        run: &'static str,
        peer: usize,
        ours: usize,
    },
}

fn run<'a>(
    peer: &'a PeerResults,
    name: &'static str,
    n: usize,
) -> Result<&'a [PeerSolution], ReportError> {
    let r = peer.runs.get(name).ok_or(ReportError::MissingRun(name))?;
    if r.len() != n {
        return Err(ReportError::Count {
            run: name,
            peer: r.len(),
            ours: n,
        });
    }
    Ok(r)
}

/// Scores everything and builds the rows.
pub fn rows(
    set: &ProblemSet,
    ours: &OurResults,
    peer: &PeerResults,
) -> Result<Vec<Row>, ReportError> {
    let model = Model::new(&Params::default());
    let n = set.instances.len();
    let ipopt = run(peer, "ipopt", n)?;
    let ipopt_ws = run(peer, "ipopt_ws", n)?;
    let mut out = Vec::with_capacity(n);
    for (i, inst) in set.instances.iter().enumerate() {
        let s = |controls: &[f64]| score(&model, &set.ocp, inst, controls);
        let peer_score = |p: &PeerSolution| p.success.then(|| s(&p.controls_n));
        let ours1 = s(&ours.qp1[i].controls_n);
        let ours2 = if ours.qp2[i].ok {
            s(&ours.qp2[i].controls_n)
        } else {
            ours1
        };
        let (a, b) = (peer_score(&ipopt[i]), peer_score(&ipopt_ws[i]));
        let reference = [a, b]
            .iter()
            .flatten()
            .map(|x| x.cost)
            .fold(f64::NAN, f64::min);
        let gap = |c: f64| 100.0 * (c - reference) / reference;
        let ipopt_us = ipopt[i].t_wall_total_s * 1e6;
        let best = if b.is_some_and(|b| a.is_none_or(|a| b.cost < a.cost)) {
            &ipopt_ws[i]
        } else {
            &ipopt[i]
        };
        let reference_assists = best.controls_n.iter().any(|u| *u > 1.0);
        out.push(Row {
            id: inst.id,
            amplitude: inst.amplitude,
            period_s: inst.period_s,
            t_s: inst.t_s,
            steps: inst.steps,
            ours1,
            ours2,
            ipopt: a,
            ipopt_ws: b,
            reference,
            gap1_pct: gap(ours1.cost),
            gap2_pct: gap(ours2.cost),
            ours1_us: ours.qp1[i].solve_us_median,
            ours2_us: ours.qp2[i].solve_us_median,
            ipopt_us,
            ipopt_call_us: ipopt[i].t_call_s * 1e6,
            ipopt_proc_us: ipopt[i].t_proc_total_s * 1e6,
            ipopt_ws_us: ipopt_ws[i].t_wall_total_s * 1e6,
            ipopt_iterations: ipopt[i].iterations,
            ipopt_ws_iterations: ipopt_ws[i].iterations,
            ratio1: ipopt_us / ours.qp1[i].solve_us_median,
            ratio2: ipopt_us / ours.qp2[i].solve_us_median,
            ours1_ip_iterations: ours.qp1[i].interior_point_iterations,
            reference_assists,
        });
    }
    Ok(out)
}

/// The q-quantile (nearest rank) of the finite values.
pub fn quantile(values: impl IntoIterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn line(label: &str, values: impl Fn() -> Vec<f64>, unit: &str, digits: usize) -> String {
    let v = values();
    format!(
        "| {label} | {:.d$} | {:.d$} | {:.d$} | {:.d$} | {unit} |\n",
        quantile(v.clone(), 0.1),
        quantile(v.clone(), 0.5),
        quantile(v.clone(), 0.9),
        quantile(v, 1.0),
        d = digits
    )
}

/// Which rows a figure of the summary is taken over.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Over {
    All,
    /// The states where IPOPT's optimum assists.
    Assisting,
}

/// One figure of the summary: label, value of a row, unit, decimals, rows.
type Figure = (&'static str, fn(&Row) -> f64, &'static str, usize, Over);

/// The figures of the summary table, in order.
const FIGURES: &[Figure] = &[
    (
        "our NMPC (1 QP) solve time",
        |r| r.ours1_us,
        "µs",
        0,
        Over::All,
    ),
    (
        "our NMPC (2 QPs) solve time",
        |r| r.ours2_us,
        "µs",
        0,
        Over::All,
    ),
    (
        "IPOPT solve time (its t_wall_total)",
        |r| r.ipopt_us,
        "µs",
        0,
        Over::All,
    ),
    (
        "IPOPT solve time (Python call)",
        |r| r.ipopt_call_us,
        "µs",
        0,
        Over::All,
    ),
    (
        "IPOPT from our warm start (t_wall_total)",
        |r| r.ipopt_ws_us,
        "µs",
        0,
        Over::All,
    ),
    (
        "IPOPT iterations",
        |r| r.ipopt_iterations as f64,
        "",
        0,
        Over::All,
    ),
    (
        "IPOPT iterations from our warm start",
        |r| r.ipopt_ws_iterations as f64,
        "",
        0,
        Over::All,
    ),
    (
        "speed ratio IPOPT / ours (1 QP)",
        |r| r.ratio1,
        "×",
        1,
        Over::All,
    ),
    (
        "speed ratio IPOPT CPU time (t_proc_total) / ours (1 QP)",
        |r| r.ipopt_proc_us / r.ours1_us,
        "×",
        1,
        Over::All,
    ),
    (
        "speed ratio IPOPT / ours (2 QPs)",
        |r| r.ratio2,
        "×",
        1,
        Over::All,
    ),
    (
        "cost gap ours (1 QP) vs IPOPT",
        |r| r.gap1_pct,
        "%",
        2,
        Over::All,
    ),
    (
        "cost gap ours (2 QPs) vs IPOPT",
        |r| r.gap2_pct,
        "%",
        2,
        Over::All,
    ),
    (
        "cost gap ours (1 QP), states where the optimum assists",
        |r| r.gap1_pct,
        "%",
        2,
        Over::Assisting,
    ),
    (
        "cost gap ours (2 QPs), states where the optimum assists",
        |r| r.gap2_pct,
        "%",
        2,
        Over::Assisting,
    ),
    (
        "bound excess on the rollout, ours (1 QP)",
        |r| r.ours1.violation_n,
        "N",
        2,
        Over::All,
    ),
    (
        "bound excess on the rollout, ours (2 QPs)",
        |r| r.ours2.violation_n,
        "N",
        2,
        Over::All,
    ),
    (
        "bound excess on the rollout, IPOPT",
        |r| r.ipopt.map_or(f64::NAN, |x| x.violation_n),
        "N",
        2,
        Over::All,
    ),
];

/// The summary table (Markdown): p10, median, p90, max of every figure.
pub fn summary(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str("| figure | p10 | median | p90 | max | unit |\n|---|---|---|---|---|---|\n");
    for &(label, value, unit, digits, over) in FIGURES {
        let values = || {
            rows.iter()
                .filter(|r| over == Over::All || r.reference_assists)
                .map(value)
                .collect::<Vec<f64>>()
        };
        s.push_str(&line(label, values, unit, digits));
    }
    let within = |f: fn(&Row) -> f64| rows.iter().filter(|r| f(r) <= 1.0).count();
    let total = |f: fn(&Row) -> f64| {
        let ours: f64 = rows.iter().map(f).sum();
        let reference: f64 = rows.iter().map(|r| r.reference).sum();
        100.0 * (ours - reference) / reference
    };
    let _ = writeln!(
        s,
        "\nStates: {} ({} where IPOPT's optimum assists; in the others the tracking target \
         is out of the actuator's reach and every solver answers zero at the same cost). \
         Cost gap ≤ 1 %: {} of them with 1 QP iteration, {} with 2. \
         Gap of the summed cost over all states: {:.2} % (1 QP), {:.2} % (2 QPs).",
        rows.len(),
        rows.iter().filter(|r| r.reference_assists).count(),
        within(|r| r.gap1_pct),
        within(|r| r.gap2_pct),
        total(|r| r.ours1.cost),
        total(|r| r.ours2.cost)
    );
    s
}

/// The per-state table (Markdown).
/// The few figures a re-run is read for, one line each: the cost gap's median
/// and p90 (all states and where the optimum assists) and the speed ratio.
pub fn headline(rows: &[Row]) -> String {
    let all = |f: fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let assisting = |f: fn(&Row) -> f64| {
        rows.iter()
            .filter(|r| r.reference_assists)
            .map(f)
            .collect::<Vec<f64>>()
    };
    let gap = |label: &str, v: Vec<f64>| {
        format!(
            "{label}: median {:.2} %, p90 {:.2} % over {} states\n",
            quantile(v.clone(), 0.5),
            quantile(v.clone(), 0.9),
            v.len()
        )
    };
    let mut text = String::new();
    text += &gap("cost gap, 1 QP, all states", all(|r| r.gap1_pct));
    text += &gap(
        "cost gap, 1 QP, where the optimum assists",
        assisting(|r| r.gap1_pct),
    );
    text += &gap("cost gap, 2 QPs, all states", all(|r| r.gap2_pct));
    text += &gap(
        "cost gap, 2 QPs, where the optimum assists",
        assisting(|r| r.gap2_pct),
    );
    for (label, v) in [
        ("our Nmpc::solve, 1 QP [us]", all(|r| r.ours1_us)),
        ("IPOPT t_wall_total [us]", all(|r| r.ipopt_us)),
        ("speed ratio IPOPT wall / ours, 1 QP", all(|r| r.ratio1)),
    ] {
        text += &format!(
            "{label}: median {:.1}, p90 {:.1}\n",
            quantile(v.clone(), 0.5),
            quantile(v, 0.9)
        );
    }
    text
}

impl Row {
    /// The instance's columns (id, A, T, t, N), joined by `separator`.
    fn instance(&self, separator: &str) -> String {
        [
            self.id.to_string(),
            self.amplitude.to_string(),
            self.period_s.to_string(),
            format!("{:.3}", self.t_s),
            self.steps.to_string(),
        ]
        .join(separator)
    }
}

pub fn per_state(rows: &[Row]) -> String {
    let mut s = String::from(
        "| id | A | T [s] | t [s] | N | J ours 1 QP | J ours 2 QP | J IPOPT | J IPOPT (our guess) | gap 1 QP [%] | gap 2 QP [%] | excess ours / IPOPT [N] | ours 1 QP [µs] | ours 2 QP [µs] | IPOPT [µs] | ratio 1 QP | ratio 2 QP |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let cost = |x: Option<Score>| x.map_or("failed".to_owned(), |x| format!("{:.4e}", x.cost));
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.4e} | {:.4e} | {} | {} | {:.2} | {:.2} | {:.2} / {} | {:.0} | {:.0} | {:.0} | {:.1} | {:.1} |",
            r.instance(" | "),
            r.ours1.cost,
            r.ours2.cost,
            cost(r.ipopt),
            cost(r.ipopt_ws),
            r.gap1_pct,
            r.gap2_pct,
            r.ours1.violation_n,
            r.ipopt
                .map_or("-".to_owned(), |x| format!("{:.2}", x.violation_n)),
            r.ours1_us,
            r.ours2_us,
            r.ipopt_us,
            r.ratio1,
            r.ratio2
        );
    }
    s
}

/// The CSV of every row.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "id,amplitude,period_s,t_s,steps,cost_ours_qp1,cost_ours_qp2,cost_ipopt,cost_ipopt_ws,cost_reference,gap_qp1_pct,gap_qp2_pct,\
         excess_ours_qp1_n,excess_ours_qp2_n,excess_ipopt_n,max_force_ours_qp1_n,max_force_ipopt_n,\
         solve_ours_qp1_us,solve_ours_qp2_us,solve_ipopt_us,call_ipopt_us,solve_ipopt_ws_us,\
         iterations_ipopt,iterations_ipopt_ws,ip_iterations_ours_qp1,ratio_qp1,ratio_qp2,reference_assists\n",
    );
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6e}"));
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.6e},{:.6e},{},{},{:.6e},{:.4},{:.4},{:.4},{:.4},{},{:.3},{},{:.1},{:.1},{:.1},{:.1},{:.1},{},{},{},{:.3},{:.3},{}",
            r.instance(","),
            r.ours1.cost,
            r.ours2.cost,
            opt(r.ipopt.map(|x| x.cost)),
            opt(r.ipopt_ws.map(|x| x.cost)),
            r.reference,
            r.gap1_pct,
            r.gap2_pct,
            r.ours1.violation_n,
            r.ours2.violation_n,
            opt(r.ipopt.map(|x| x.violation_n)),
            r.ours1.max_force_n,
            opt(r.ipopt.map(|x| x.max_force_n)),
            r.ours1_us,
            r.ours2_us,
            r.ipopt_us,
            r.ipopt_call_us,
            r.ipopt_ws_us,
            r.ipopt_iterations,
            r.ipopt_ws_iterations,
            r.ours1_ip_iterations,
            r.ratio1,
            r.ratio2,
            u8::from(r.reference_assists)
        );
    }
    s
}

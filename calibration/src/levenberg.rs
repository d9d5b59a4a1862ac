//! Levenberg–Marquardt on a residual function, every linear solve through
//! faer's dense QR, and the covariance of the estimate at the optimum.
//!
//! Each step solves the damped Gauss–Newton problem as the least-squares
//! system [J; √λ·D] δ = [−r; 0] (Marquardt's scaling, D = the column norms
//! of J), so the normal equations and their squared condition number are
//! never formed for the step. The Jacobian is a central difference of the
//! residual function: the residuals of a simulation have no closed-form
//! derivative in the parameters.

use faer::linalg::solvers::DenseSolveCore;
use faer::prelude::*;
use faer::{Mat, Side};
use serde::Serialize;

/// Levenberg–Marquardt iterations each fit may take by default.
pub const DEFAULT_MAX_ITERATIONS: usize = 50;

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Convergence {
    /// The relative step fell below `step_tolerance`.
    SmallStep,
    /// The cost fell by less than `cost_tolerance` relatively.
    SmallCostChange,
    /// The gradient Jᵀr vanished (relative to the cost).
    SmallGradient,
    /// `max_iterations` were spent: not converged.
    IterationLimit,
    /// No damping found a step that lowers the cost: not converged.
    NoDescent,
}

impl Convergence {
    pub fn converged(self) -> bool {
        !matches!(self, Convergence::IterationLimit | Convergence::NoDescent)
    }

    pub fn describe(self) -> &'static str {
        match self {
            Convergence::SmallStep => "converged: the step became negligible",
            Convergence::SmallCostChange => "converged: the cost stopped decreasing",
            Convergence::SmallGradient => "converged: the gradient vanished",
            Convergence::IterationLimit => "NOT converged: iteration limit",
            Convergence::NoDescent => "NOT converged: no step lowers the cost",
        }
    }
}

/// Stopping rules.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub max_iterations: usize,
    pub step_tolerance: f64,
    pub cost_tolerance: f64,
    pub gradient_tolerance: f64,
    /// Central-difference step, relative to each parameter.
    pub difference_step: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            step_tolerance: 1e-9,
            cost_tolerance: 1e-12,
            gradient_tolerance: 1e-12,
            difference_step: 1e-6,
        }
    }
}

/// The optimum and what the iteration saw.
#[derive(Debug, Clone)]
pub struct Solution {
    pub parameters: Vec<f64>,
    pub residuals: Vec<f64>,
    /// J at the optimum, one row per residual.
    pub jacobian: Mat<f64>,
    pub iterations: usize,
    /// Residual-function calls, the Jacobian's included.
    pub evaluations: usize,
    pub convergence: Convergence,
}

impl Solution {
    /// Root mean square of the residuals.
    pub fn residual_rms(&self) -> f64 {
        rms(&self.residuals)
    }

    /// Residual variance × (JᵀJ)⁻¹ (Gauss–Newton's asymptotic covariance), or
    /// None when JᵀJ is not positive definite (a parameter the data do not
    /// determine).
    pub fn covariance(&self) -> Option<Mat<f64>> {
        let (n, m) = (self.jacobian.nrows(), self.jacobian.ncols());
        if n <= m {
            return None;
        }
        let variance = self.residuals.iter().map(|r| r * r).sum::<f64>() / (n - m) as f64;
        let normal = self.jacobian.transpose() * &self.jacobian;
        let inverse = normal.llt(Side::Lower).ok()?.inverse();
        Some(Mat::from_fn(m, m, |i, j| variance * inverse[(i, j)]))
    }

    /// Singular values of J with unit-norm columns, largest first: their
    /// ratio tells whether the parameters are separable, whatever their scale.
    pub fn scaled_singular_values(&self) -> Vec<f64> {
        let j = &self.jacobian;
        let norms: Vec<f64> = (0..j.ncols()).map(|c| j.col(c).norm_l2()).collect();
        let scaled = Mat::from_fn(j.nrows(), j.ncols(), |r, c| {
            if norms[c] > 0.0 {
                j[(r, c)] / norms[c]
            } else {
                0.0
            }
        });
        scaled.singular_values().unwrap_or_default()
    }
}

pub fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

/// Minimises ½‖r(p)‖² from `start`. `residual(p, r)` fills r (its length is
/// `residual_count`) and returns false where it cannot be evaluated (the
/// step is then refused, as one that raises the cost).
pub fn minimise(
    start: &[f64],
    residual_count: usize,
    settings: &Settings,
    mut residual: impl FnMut(&[f64], &mut [f64]) -> bool,
) -> Option<Solution> {
    let m = start.len();
    let mut evaluations = 0;
    let mut evaluate = |p: &[f64], r: &mut [f64]| {
        evaluations += 1;
        residual(p, r) && r.iter().all(|v| v.is_finite())
    };
    let mut p = start.to_vec();
    let mut r = vec![0.0; residual_count];
    if !evaluate(&p, &mut r) {
        return None;
    }
    let mut cost = half_square(&r);
    let mut lambda = 1e-3;
    let mut jacobian = Mat::zeros(residual_count, m);
    let mut trial = vec![0.0; m];
    let mut r_trial = vec![0.0; residual_count];
    let mut convergence = Convergence::IterationLimit;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        iterations += 1;
        if !difference_jacobian(&p, settings.difference_step, &mut jacobian, &mut evaluate) {
            return None;
        }
        let gradient = gradient(&jacobian, &r);
        if gradient
            .iter()
            .all(|g| g.abs() <= settings.gradient_tolerance * cost.max(1e-300))
        {
            convergence = Convergence::SmallGradient;
            break;
        }
        let trial_point = Trial {
            p: &p,
            cost,
            point: &mut trial,
            residuals: &mut r_trial,
        };
        let accepted = trial_point.descend(&jacobian, &r, &mut lambda, settings, &mut evaluate);
        let step = match accepted {
            Ok(step) => step,
            Err(stop) => {
                convergence = stop;
                break;
            }
        };
        let new_cost = half_square(&r_trial);
        let cost_change = (cost - new_cost) / cost.max(1e-300);
        p.copy_from_slice(&trial);
        std::mem::swap(&mut r, &mut r_trial);
        cost = new_cost;
        let step_norm = norm(&step);
        if step_norm <= settings.step_tolerance * (norm(&p) + settings.step_tolerance) {
            convergence = Convergence::SmallStep;
            break;
        }
        if cost_change <= settings.cost_tolerance {
            convergence = Convergence::SmallCostChange;
            break;
        }
    }
    if !difference_jacobian(&p, settings.difference_step, &mut jacobian, &mut evaluate) {
        return None;
    }
    Some(Solution {
        parameters: p,
        residuals: r,
        jacobian,
        iterations,
        evaluations,
        convergence,
    })
}

/// A trial point of one iteration: where it starts (`p` at `cost`) and the
/// buffers the trial point and its residuals are written to.
struct Trial<'a> {
    p: &'a [f64],
    cost: f64,
    point: &'a mut [f64],
    residuals: &'a mut [f64],
}

impl Trial<'_> {
    /// Damps the Gauss–Newton step until it lowers the cost (the step,
    /// `point` and `residuals` hold the new point) or cannot (why it stops);
    /// `lambda` is left at the damping for the next iteration.
    fn descend(
        self,
        jacobian: &Mat<f64>,
        r: &[f64],
        lambda: &mut f64,
        settings: &Settings,
        evaluate: &mut impl FnMut(&[f64], &mut [f64]) -> bool,
    ) -> Result<Vec<f64>, Convergence> {
        let scale = marquardt_scale(jacobian);
        loop {
            let step = damped_step(jacobian, r, &scale, *lambda);
            for ((t, p), d) in self.point.iter_mut().zip(self.p).zip(&step) {
                *t = p + d;
            }
            let evaluated = evaluate(self.point, self.residuals);
            if evaluated && half_square(self.residuals) < self.cost {
                *lambda = (*lambda / 3.0).max(1e-12);
                return Ok(step);
            }
            // Damping shrank the step below the step tolerance, the trial
            // could be evaluated and it still does not lower the cost: p is
            // a minimum to the resolution of the cost's own rounding
            // (MINPACK's test on a trust region that has shrunk below xtol),
            // not a failure to descend.
            let negligible =
                norm(&step) <= settings.step_tolerance * (norm(self.p) + settings.step_tolerance);
            if evaluated && negligible {
                return Err(Convergence::SmallStep);
            }
            *lambda *= 4.0;
            if *lambda > 1e12 {
                return Err(Convergence::NoDescent);
            }
        }
    }
}

/// D of Marquardt's damping: the column norms of J, floored so that a
/// column the residuals ignore still gets a (tiny) damping and a zero step.
fn marquardt_scale(jacobian: &Mat<f64>) -> Vec<f64> {
    let norms: Vec<f64> = (0..jacobian.ncols())
        .map(|c| jacobian.col(c).norm_l2())
        .collect();
    let floor = (1e-8 * norms.iter().copied().fold(0.0, f64::max)).max(1e-300);
    norms.into_iter().map(|n| n.max(floor)).collect()
}

/// δ minimising ‖Jδ + r‖² + λ‖Dδ‖², through faer's QR of the stacked system.
fn damped_step(jacobian: &Mat<f64>, r: &[f64], scale: &[f64], lambda: f64) -> Vec<f64> {
    let (n, m) = (jacobian.nrows(), jacobian.ncols());
    let root = lambda.sqrt();
    let stacked = Mat::from_fn(n + m, m, |i, j| {
        if i < n {
            jacobian[(i, j)]
        } else if i - n == j {
            root * scale[j]
        } else {
            0.0
        }
    });
    let rhs = Mat::from_fn(n + m, 1, |i, _| if i < n { -r[i] } else { 0.0 });
    let step = stacked.qr().solve_lstsq(&rhs);
    (0..m).map(|j| step[(j, 0)]).collect()
}

/// Central differences, column by column; false if an evaluation failed.
fn difference_jacobian(
    p: &[f64],
    relative_step: f64,
    jacobian: &mut Mat<f64>,
    evaluate: &mut impl FnMut(&[f64], &mut [f64]) -> bool,
) -> bool {
    let n = jacobian.nrows();
    let mut shifted = p.to_vec();
    let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
    for j in 0..p.len() {
        let h = relative_step * p[j].abs().max(1e-3);
        shifted[j] = p[j] + h;
        let ok_plus = evaluate(&shifted, &mut plus);
        shifted[j] = p[j] - h;
        let ok_minus = evaluate(&shifted, &mut minus);
        shifted[j] = p[j];
        if !(ok_plus && ok_minus) {
            return false;
        }
        for i in 0..n {
            jacobian[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    true
}

fn gradient(jacobian: &Mat<f64>, r: &[f64]) -> Vec<f64> {
    (0..jacobian.ncols())
        .map(|j| (0..r.len()).map(|i| jacobian[(i, j)] * r[i]).sum())
        .collect()
}

fn half_square(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a·exp(b·t), a classic nonlinear fit with a known answer.
    #[test]
    fn fits_an_exponential_and_its_covariance_shrinks_with_noise() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let noise = |i: usize| 1e-3 * ((i * 7919 % 13) as f64 - 6.0);
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 2.0 * (-0.7 * t).exp() + noise(i))
            .collect();
        let solution = minimise(&[1.0, -0.1], t.len(), &Settings::default(), |p, r| {
            for ((r, t), y) in r.iter_mut().zip(&t).zip(&y) {
                *r = p[0] * (p[1] * t).exp() - y;
            }
            true
        })
        .unwrap();
        assert!(
            solution.convergence.converged(),
            "{:?}",
            solution.convergence
        );
        let p = &solution.parameters;
        assert!(
            (p[0] - 2.0).abs() < 5e-3 && (p[1] + 0.7).abs() < 5e-3,
            "{p:?}"
        );
        let covariance = solution.covariance().unwrap();
        let sd_a = covariance[(0, 0)].sqrt();
        assert!(sd_a > 1e-5 && sd_a < 5e-3, "{sd_a}");
        assert!((p[0] - 2.0).abs() < 4.0 * sd_a, "{p:?} ± {sd_a}");
    }

    /// A cost that only a grid of parameter values resolves, as a
    /// simulation's last digits are: from a grid point next to the minimum
    /// no step lowers the cost, and that is convergence, not a failure.
    #[test]
    fn a_minimum_at_the_costs_resolution_is_converged_not_stuck() {
        let on_grid = |p: f64| ((p * 1e7) - (p * 1e7).round()).abs() < 1e-3;
        let solution = minimise(&[2.0], 10, &Settings::default(), |p, r| {
            let off_grid = if on_grid(p[0]) { 0.0 } else { 1e-6 };
            for r in r.iter_mut() {
                *r = (p[0] - 2.000_000_03) + off_grid;
            }
            true
        })
        .unwrap();
        assert_eq!(solution.convergence, Convergence::SmallStep);
        assert_eq!(solution.parameters[0], 2.0);
    }

    #[test]
    fn a_parameter_the_residuals_ignore_has_no_covariance() {
        let solution = minimise(&[1.0, 1.0], 10, &Settings::default(), |p, r| {
            for (i, r) in r.iter_mut().enumerate() {
                *r = p[0] * i as f64 - 3.0 * i as f64;
            }
            true
        })
        .unwrap();
        assert!((solution.parameters[0] - 3.0).abs() < 1e-9);
        assert!(solution.covariance().is_none());
        assert_eq!(solution.scaled_singular_values().last(), Some(&0.0));
    }
}

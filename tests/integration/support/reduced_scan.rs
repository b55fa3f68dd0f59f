//! An independent reference for the statics: for a dense grid of rotations θ over a whole turn,
//! the translation that balances the forces (Levenberg–Marquardt on the force residual, a
//! different method from the library's energy-Newton) and the moment M(θ) that holds it.
//! A moment M has an equilibrium exactly where M(θ) − M changes sign between grid points.
//! Shared by tests/integration/statics_campaign.rs and examples/statics_campaign.rs.

use nalgebra::{Matrix2, Vector2, Vector3};
use talus::statics::model::PlanarModel;

/// Grid step of the scan [rad]: 0.2°.
pub const STEP_RAD: f64 = std::f64::consts::PI / 900.0;

/// M(θ) [N·m, the paper's sense] on a grid of one whole turn, θ from −π.
pub struct ReducedScan {
    pub theta: Vec<f64>,
    pub moment_nm: Vec<f64>,
}

/// Forces balanced at θ by LM on (ΣFx, ΣFy) from p0, restarted from nearby points where LM
/// stalls on a kink (a cable or contact engaging); None if none converges.
fn balance(model: &PlanarModel, theta: f64, p0: Vector2<f64>) -> Option<Vector2<f64>> {
    [p0, Vector2::zeros(), p0 + Vector2::new(0.01, 0.0), p0 + Vector2::new(0.0, -0.01), p0 + Vector2::new(-0.01, 0.01)]
        .into_iter()
        .find_map(|start| lm_balance(model, theta, start))
}

/// LM on the forces to 1e-11 N or, where the elements carry large forces, to 1e-12 of them
/// (rounding).
fn lm_balance(model: &PlanarModel, theta: f64, p0: Vector2<f64>) -> Option<Vector2<f64>> {
    let mut p = p0;
    let mut mu = 1e-3;
    for _ in 0..500 {
        let q = Vector3::new(theta, p.x, p.y);
        let (r, j) = model.residual_and_jacobian(&q, &talus::statics::model::PlanarLoad::default());
        let f = Vector2::new(r[0], r[1]);
        let state = model.state(&q);
        let carried: f64 =
            state.cables.iter().map(|c| c.force).sum::<f64>() + state.contacts.iter().map(|c| c.force).sum::<f64>();
        if f.abs().sum() < 1e-11_f64.max(1e-12 * carried) {
            return Some(p);
        }
        let jp = Matrix2::new(j[(0, 1)], j[(0, 2)], j[(1, 1)], j[(1, 2)]);
        let jtj = jp.transpose() * jp;
        loop {
            let scale = jtj.diagonal().max().max(1e-300);
            let a = jtj + Matrix2::identity() * (mu * scale);
            let step = a.try_inverse().map(|inv| -(inv * (jp.transpose() * f)))?;
            let step = if step.norm() > 2.0 { step * (2.0 / step.norm()) } else { step };
            let t = p + step;
            let rt = model.residual(&Vector3::new(theta, t.x, t.y), &talus::statics::model::PlanarLoad::default());
            if rt[0].is_finite() && rt[0].powi(2) + rt[1].powi(2) < f.norm_squared() {
                p = t;
                mu = (mu / 3.0).max(1e-12);
                break;
            }
            mu *= 4.0;
            if mu > 1e12 {
                return None;
            }
        }
    }
    None
}

impl ReducedScan {
    /// Scans M(θ) over [−π, π), marching from θ = 0 both ways with warm starts.
    pub fn of(model: &PlanarModel) -> ReducedScan {
        let n = (std::f64::consts::TAU / STEP_RAD).round() as usize;
        let theta: Vec<f64> = (0..n).map(|i| -std::f64::consts::PI + i as f64 * STEP_RAD).collect();
        let zero = n / 2;
        let mut moment_nm = vec![f64::NAN; n];
        for range in [(zero..n).collect::<Vec<_>>(), (0..zero).rev().collect()] {
            let mut p = Vector2::zeros();
            for i in range {
                if let Some(b) = balance(model, theta[i], p) {
                    p = b;
                    moment_nm[i] = model
                        .residual(&Vector3::new(theta[i], p.x, p.y), &talus::statics::model::PlanarLoad::default())[2]
                        / 1000.0;
                }
            }
        }
        ReducedScan { theta, moment_nm }
    }

    /// Grid cells [i, i+1] (cyclic) across which M(θ) − m changes sign or touches zero.
    pub fn roots(&self, m: f64) -> Vec<usize> {
        let n = self.theta.len();
        (0..n)
            .filter(|&i| {
                let (a, b) = (self.moment_nm[i] - m, self.moment_nm[(i + 1) % n] - m);
                a.is_finite() && b.is_finite() && (a == 0.0 || a * b < 0.0)
            })
            .collect()
    }

    /// The rotations [deg] of grid points the reference could not balance.
    pub fn unbalanced_deg(&self) -> Vec<f64> {
        self.theta.iter().zip(&self.moment_nm).filter(|(_, m)| !m.is_finite()).map(|(t, _)| t.to_degrees()).collect()
    }

    /// The first root of M(θ) − m met from θ0 going the way a load m applied at an equilibrium
    /// under m0 turns the joint (θ falls as the paper's moment grows): its grid cell's ends.
    pub fn first_root_from(&self, theta0: f64, m0: f64, m: f64) -> Option<(f64, f64)> {
        let n = self.theta.len() as isize;
        let start = ((theta0 + std::f64::consts::PI) / STEP_RAD).floor() as isize;
        let dir: isize = if m > m0 { -1 } else { 1 };
        let at = |k: isize| self.moment_nm[k.rem_euclid(n) as usize] - m;
        let mut k = start;
        for _ in 0..n {
            let (a, b) = (at(k), at(k + 1));
            if a.is_finite() && b.is_finite() && (a == 0.0 || b == 0.0 || a * b < 0.0) {
                let lo = self.theta[k.rem_euclid(n) as usize];
                return Some((lo, lo + STEP_RAD));
            }
            k += dir;
        }
        None
    }
}

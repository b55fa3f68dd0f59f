//! How a ligament's fit (Eq. 10) moves with its targets, by the implicit function theorem: at
//! the minimum the gradient g(x) = Σ_j w_j² (F(ε_j; x) − t_j) ∂F/∂x(ε_j; x) vanishes, so
//! dx = −(∂g/∂x)⁻¹ (∂g/∂ε dε + ∂g/∂t dt), with ∂g/∂x the exact Hessian of the least-squares
//! objective (the law's second derivatives included, from dual numbers), not Gauss–Newton's.

use nalgebra::{Matrix2, Vector2};

use super::ligament::FitReport;
use crate::error::{Error, Result};
use crate::model::law::Law;
use crate::solver::dual::{Dual, Real};

/// ½ ∇ of Σ_j w_j² (F(ε_j; A, B) − t_j)² in (A, B).
fn gradient<T: Real>(law: Law, x: [T; 2], strain: &[T], target: &[T], weight: &[f64]) -> [T; 2] {
    let mut g = [T::c(0.0); 2];
    for ((&e, &t), &w) in strain.iter().zip(target).zip(weight) {
        let f = law.eval(x, e);
        let r = (f.force - t) * (w * w);
        g = [g[0] + r * f.d_params[0], g[1] + r * f.d_params[1]];
    }
    g
}

/// The fitted (A, B) of one ligament as dual numbers: their derivatives are those of its
/// targets' (`strain`, `target`, as dual numbers) carried through the fit's optimality
/// condition. A parameter held fixed takes the derivative of its value (`fixed`, that of the
/// literature value it was fixed at, or none for a given number); one on a bound has none.
/// Err for a fit tied to other ligaments, or whose Hessian is not positive definite there.
pub(crate) fn fit_tangent<const N: usize>(
    law: Law,
    fit: &FitReport,
    strain: &[Dual<N>],
    target: &[Dual<N>],
    weight: &[f64],
    fixed: [Option<Dual<N>>; 2],
) -> Result<[Dual<N>; 2]> {
    let fail = |why: String| Error::numerical(format!("the sensitivities of ligament {}'s fit", fit.name), why);
    if !fit.tied_with.is_empty() {
        return Err(fail(format!("it is tied to {:?}; exact sensitivities cover untied fits only", fit.tied_with)));
    }
    let x = [fit.a, fit.b];
    let on_bound = |label: &str| fit.active_bounds.iter().any(|b| b.split_whitespace().next() == Some(label));
    let free: Vec<usize> = (0..2).filter(|&k| fixed[k].is_none() && !on_bound(["A", "B"][k])).collect();
    let mut out: [Dual<N>; 2] = std::array::from_fn(|k| fixed[k].unwrap_or(Dual::c(x[k])));
    if free.is_empty() {
        return Ok(out);
    }
    // The Hessian: the gradient with (A, B) seeded, the targets constant.
    let values = |v: &[Dual<N>]| v.iter().map(|d| Dual::<2>::c(d.v)).collect::<Vec<_>>();
    let h = gradient(
        law,
        [Dual::<2>::variable(x[0], 0), Dual::variable(x[1], 1)],
        &values(strain),
        &values(target),
        weight,
    );
    // The mixed derivatives: (A, B) at the fit (held values with their own derivatives), the
    // targets with theirs.
    let g = gradient(law, out, strain, target, weight);
    let hessian = Matrix2::new(h[0].d[0], h[0].d[1], h[1].d[0], h[1].d[1]);
    let positive = |m: f64| m.is_finite() && m > 0.0;
    match free.as_slice() {
        [k] => {
            let hk = hessian[(*k, *k)];
            if !positive(hk) {
                return Err(fail(format!("d2/d{}2 of the objective is {hk:e}, not > 0", ["A", "B"][*k])));
            }
            out[*k] = Dual::with_gradient(x[*k], g[*k].d.map(|v| -v / hk));
        }
        _ => {
            let chol = hessian.cholesky().ok_or_else(|| {
                fail(format!("the Hessian of the objective in (A, B), {hessian:?}, is not positive definite"))
            })?;
            let mut da = [0.0; N];
            let mut db = [0.0; N];
            for j in 0..N {
                let d = chol.solve(&Vector2::new(-g[0].d[j], -g[1].d[j]));
                (da[j], db[j]) = (d[0], d[1]);
            }
            out = [Dual::with_gradient(x[0], da), Dual::with_gradient(x[1], db)];
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::ligament::{fit_group, GroupMember, Member};
    use crate::solver::driver::SolverSettings;
    use crate::solver::statistics::Sigma;

    fn fit(strain: &[f64], target: &[f64]) -> FitReport {
        let member = GroupMember {
            name: "L".into(),
            member: Member::new(strain.to_vec(), target.to_vec()),
            literature: [30.0, 20.0],
            fixed: [None; 2],
            start_b: None,
        };
        let open = [[0.0, f64::INFINITY], [0.0, f64::INFINITY]];
        fit_group(Law::Funk, &[member], [false; 2], &open, &SolverSettings::default(), Sigma::Relative)
            .unwrap()
            .pop()
            .unwrap()
    }

    /// d(A, B)/d(target j) against central differences of refits, for noisy points.
    #[test]
    fn the_fit_moves_with_its_targets_as_refits_do() {
        let strain = [0.012, 0.021, 0.034, -0.01];
        let truth = [40.0, 25.0];
        let target: Vec<f64> =
            strain.iter().zip([0.3, -0.2, 0.25, 0.4]).map(|(&e, n)| Law::Funk.force(truth, e) + n).collect();
        let base = fit(&strain, &target);
        let seeded = |v: &[f64], offset: usize| -> Vec<Dual<8>> {
            v.iter().enumerate().map(|(j, &x)| Dual::variable(x, offset + j)).collect()
        };
        let [a, b] =
            fit_tangent(Law::Funk, &base, &seeded(&strain, 0), &seeded(&target, 4), &[1.0; 4], [None; 2]).unwrap();
        for k in 0..8 {
            if k == 3 {
                continue; // the slack point's strain: no derivative either way
            }
            let h = if k < 4 { 1e-7 } else { 1e-5 };
            let refit = |s: f64| {
                let (mut e, mut t) = (strain.to_vec(), target.clone());
                if k < 4 {
                    e[k] += s
                } else {
                    t[k - 4] += s
                }
                let f = fit(&e, &t);
                [f.a, f.b]
            };
            let (p, m) = (refit(h), refit(-h));
            let fd = [(p[0] - m[0]) / (2.0 * h), (p[1] - m[1]) / (2.0 * h)];
            for (exact, fd) in [(a.d[k], fd[0]), (b.d[k], fd[1])] {
                assert!((exact - fd).abs() <= 1e-5 * fd.abs().max(1e-3), "input {k}: {exact} vs {fd}");
            }
        }
        assert_eq!((a.v, b.v), (base.a, base.b));
    }
}

//! Ligament force–strain laws (Eq. 6): tension-only, two parameters each.

use serde::{Deserialize, Serialize};

use crate::solver::dual::Real;

/// A ligament law F(ε; A, B), zero for ε ≤ 0 (Eq. 8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// Funk et al. 2000: F = A (exp(Bε) − 1); continuous, zero at slack. The default.
    #[default]
    Funk,
    /// Eq. (6) as printed in the paper: F = A exp(Bε − 1); jumps to A/e at slack.
    Literal,
    /// Blankevoort et al. 1991, toe then linear: F = k ε² / (4 ε_l) for 0 ≤ ε ≤ 2 ε_l, and
    /// F = k (ε − ε_l) beyond; here A = k (in N) and B = ε_l (the toe ends at 2 ε_l).
    Blankevoort,
}

/// Force and its derivatives at one strain, in f64 or in a dual number (whose own
/// derivatives then carry second derivatives of the law, as the calibration's sensitivities need).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawEval<T = f64> {
    /// Force magnitude \[N\].
    pub force: T,
    /// dF/dε \[N\]; at ε = 0 exactly, the right derivative (stiffness of loading out of slack).
    pub d_strain: T,
    /// dF/dA and dF/dB.
    pub d_params: [T; 2],
}

impl Law {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Law::Funk => "funk",
            Law::Literal => "literal",
            Law::Blankevoort => "blankevoort",
        }
    }

    /// Whether the force jumps at slack (from 0 to A/e for `literal`): near such a kink no
    /// pose may balance a load to the tolerance.
    pub(crate) fn jumps_at_slack(self) -> bool {
        self == Law::Literal
    }

    /// The equation, for reports.
    pub(crate) fn formula(self) -> &'static str {
        match self {
            Law::Funk => "F = A (exp(B eps) - 1) for eps > 0, else 0 (Funk et al. 2000)",
            Law::Literal => "F = A exp(B eps - 1) for eps > 0, else 0 (Eq. 6 as printed)",
            Law::Blankevoort => {
                "F = A eps^2 / (4 B) for 0 <= eps <= 2B, A (eps - B) beyond, else 0 (Blankevoort 1991; A = k, B = eps_l)"
            }
        }
    }

    /// B of a law whose strain is `ratio` times another's, so that both have the same shape:
    /// F(ratio·ε; A, B') = c F(ε; A, B) for every ε. B/ratio (c = 1) for the exponential laws,
    /// B·ratio (c = ratio) for Blankevoort's, whose B is a strain.
    pub(crate) fn b_for_strain_ratio(self, b: f64, ratio: f64) -> f64 {
        match self {
            Law::Funk | Law::Literal => b / ratio,
            Law::Blankevoort => b * ratio,
        }
    }

    /// Force magnitude \[N\] at strain ε for parameters [A, B].
    pub fn force<T: Real>(self, [a, b]: [T; 2], strain: T) -> T {
        self.eval([a, b], strain).force
    }

    /// Force with its strain and parameter derivatives; one `exp` for a taut ligament, none
    /// for a slack one.
    pub fn eval<T: Real>(self, [a, b]: [T; 2], strain: T) -> LawEval<T> {
        let g = self.shape(b, strain);
        LawEval { force: a * g.force, d_strain: a * g.d_strain, d_params: [g.force, a * g.d_params[1]] }
    }

    /// Strain energy per unit slack length \[N\], ∫₀^ε F dε (zero when slack): the potential whose
    /// strain derivative is the force, so that equilibria of the planar model are stationary
    /// points of one energy and the tangent stiffness is symmetric.
    pub fn energy(self, [a, b]: [f64; 2], strain: f64) -> f64 {
        if strain <= 0.0 {
            return 0.0;
        }
        let x = b * strain;
        match self {
            // A (expm1(Bε)/B − ε) = A ε (expm1(x) − x)/x, by its series where x is small.
            Law::Funk => a * strain * excess_over_linear(x),
            // A e⁻¹ (exp(Bε) − 1)/B = A e⁻¹ ε expm1(x)/x.
            Law::Literal => {
                let ratio = if x.abs() < 1e-8 { 1.0 + x / 2.0 } else { x.exp_m1() / x };
                a * strain * ratio / std::f64::consts::E
            }
            Law::Blankevoort => {
                let el = b;
                if strain <= 2.0 * el {
                    a * strain.powi(3) / (12.0 * el)
                } else {
                    a * (2.0 * el * el / 3.0 + ((strain - el).powi(2) - el * el) / 2.0)
                }
            }
        }
    }

    /// The law at A = 1, g(ε; B): every law here is linear in A (F = A g), which lets a fit
    /// eliminate A exactly (variable projection); `d_params[1]` is ∂g/∂B.
    pub fn shape<T: Real>(self, b: T, strain: T) -> LawEval<T> {
        if strain.value() < 0.0 {
            let zero = T::c(0.0);
            return LawEval { force: zero, d_strain: zero, d_params: [zero; 2] };
        }
        match self {
            Law::Funk => {
                let g = (b * strain).exp_m1();
                exponential(b, strain, g, g + 1.0)
            }
            Law::Literal => {
                let e = (b * strain - 1.0).exp();
                exponential(b, strain, e, e)
            }
            Law::Blankevoort => blankevoort(b, strain),
        }
    }
}

/// g for ε ≥ 0 with dg/dε = B·e, where e is the exponential in g (Eq. 6 and Funk's law). At
/// ε = 0 the force is zero and d_strain is the right derivative.
fn exponential<T: Real>(b: T, strain: T, g: T, e: T) -> LawEval<T> {
    if strain.value() == 0.0 {
        let zero = T::c(0.0);
        return LawEval { force: zero, d_strain: b * e, d_params: [zero; 2] };
    }
    LawEval { force: g, d_strain: b * e, d_params: [g, strain * e] }
}

/// (expm1(x) − x)/x, with its Taylor series below |x| = 0.01 where the difference cancels.
fn excess_over_linear(x: f64) -> f64 {
    if x.abs() < 0.01 {
        x * (1.0 / 2.0 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x * (1.0 / 720.0)))))
    } else {
        (x.exp_m1() - x) / x
    }
}

/// Blankevoort's toe-linear law at ε ≥ 0 and k = 1, with transition parameter ε_l = `el`.
fn blankevoort<T: Real>(el: T, strain: T) -> LawEval<T> {
    if strain.value() <= 2.0 * el.value() {
        let q = strain * strain / (el * 4.0);
        LawEval { force: q, d_strain: strain / (el * 2.0), d_params: [q, -q / el] }
    } else {
        LawEval { force: strain - el, d_strain: T::c(1.0), d_params: [strain - el, T::c(-1.0)] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn funk_hand_values() {
        // A = 2, B = 10, ε = 0.1: F = 2 (e − 1) = 3.43656365691809.
        let f = Law::Funk.eval([2.0, 10.0], 0.1);
        assert!((f.force - 3.436_563_656_918_09).abs() < 1e-13);
        assert!((f.d_strain - 20.0 * std::f64::consts::E).abs() < 1e-12);
        assert!((f.d_params[0] - 1.718_281_828_459_045).abs() < 1e-14);
        assert!((f.d_params[1] - 0.2 * std::f64::consts::E).abs() < 1e-14);
        assert_eq!(Law::Funk.force([2.0, 10.0], 0.0), 0.0);
        assert_eq!(Law::Funk.force([2.0, 10.0], -0.3), 0.0);
    }

    #[test]
    fn literal_jumps_to_a_over_e_at_slack() {
        let just_taut = Law::Literal.force([3.0, 5.0], 1e-300);
        assert!((just_taut - 3.0 / std::f64::consts::E).abs() < 1e-15);
        assert_eq!(Law::Literal.force([3.0, 5.0], 0.0), 0.0);
        // A = 3, B = 5, ε = 0.2: F = 3 exp(0) = 3.
        assert!((Law::Literal.force([3.0, 5.0], 0.2) - 3.0).abs() < 1e-15);
    }

    #[test]
    fn blankevoort_hand_values_and_continuity() {
        // k = 100 N, ε_l = 0.03: toe F(0.03) = 100·0.0009/0.12 = 0.75; linear F(0.1) = 7.
        assert!((Law::Blankevoort.force([100.0, 0.03], 0.03) - 0.75).abs() < 1e-14);
        assert!((Law::Blankevoort.force([100.0, 0.03], 0.1) - 7.0).abs() < 1e-13);
        let (below, above) =
            (Law::Blankevoort.eval([100.0, 0.03], 0.06 - 1e-12), Law::Blankevoort.eval([100.0, 0.03], 0.06 + 1e-12));
        assert!((below.force - above.force).abs() < 1e-9 && (below.d_strain - above.d_strain).abs() < 1e-7);
        assert_eq!(Law::Blankevoort.force([100.0, 0.03], -0.01), 0.0);
    }

    #[test]
    fn a_strain_mapped_b_keeps_the_shape_of_the_law() {
        for (law, [a, b]) in [(Law::Funk, [0.3, 34.62]), (Law::Literal, [0.3, 34.62]), (Law::Blankevoort, [90.0, 0.03])]
        {
            for ratio in [2.5, 0.4, 1.7] {
                let mapped = law.b_for_strain_ratio(b, ratio);
                let c = if law == Law::Blankevoort { ratio } else { 1.0 };
                for eps in [0.02, 0.05, 0.11, 0.2] {
                    let (f3, f2) = (law.force([a, b], eps), law.force([a, mapped], ratio * eps));
                    assert!((f2 - c * f3).abs() <= 1e-12 * f3.abs(), "{law:?} ratio {ratio}: {f2} vs {f3}");
                }
            }
        }
    }

    #[test]
    fn energy_hand_values() {
        // Funk, A = 2, B = 10, ε = 0.1: 2 (expm1(1)/10 − 0.1) = 0.1436563656918090.
        assert!((Law::Funk.energy([2.0, 10.0], 0.1) - 0.143_656_365_691_809).abs() < 1e-15);
        // Literal, A = 3, B = 5, ε = 0.2: 3 e⁻¹ (e − 1)/5 = 0.3792723....
        let hand = 3.0 / std::f64::consts::E * (std::f64::consts::E - 1.0) / 5.0;
        assert!((Law::Literal.energy([3.0, 5.0], 0.2) - hand).abs() < 1e-15);
        // Blankevoort k = 100, ε_l = 0.03: toe 100·0.03³/0.36 = 0.0075; linear at 0.1:
        // 100 (2·0.0009/3 + (0.0049 − 0.0009)/2) = 0.26.
        assert!((Law::Blankevoort.energy([100.0, 0.03], 0.03) - 0.0075).abs() < 1e-15);
        assert!((Law::Blankevoort.energy([100.0, 0.03], 0.1) - 0.26).abs() < 1e-14);
        for law in [Law::Funk, Law::Literal, Law::Blankevoort] {
            assert_eq!(law.energy([2.0, 0.1], 0.0), 0.0);
            assert_eq!(law.energy([2.0, 0.1], -0.2), 0.0);
        }
        // B = 0: the Funk law carries no force and stores nothing.
        assert_eq!(Law::Funk.energy([2.0, 0.0], 0.3), 0.0);
    }

    #[test]
    fn energy_derivative_is_the_force() {
        for (law, p) in
            [(Law::Funk, [0.2868, 34.62]), (Law::Literal, [0.2868, 34.62]), (Law::Blankevoort, [120.0, 0.05])]
        {
            for eps in [1e-5, 0.003, 0.008, 0.031, 0.09, 0.4] {
                let h = 1e-6 * eps;
                let fd = (law.energy(p, eps + h) - law.energy(p, eps - h)) / (2.0 * h);
                let f = law.force(p, eps);
                assert!((fd - f).abs() <= 1e-6 * f.abs() + 1e-12, "{law:?} at {eps}: {fd} vs {f}");
            }
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        for (law, eps) in [(Law::Funk, 0.031), (Law::Literal, 0.031), (Law::Blankevoort, 0.4), (Law::Blankevoort, 0.9)]
        {
            let (p, h) = (if law == Law::Blankevoort { [120.0, 0.25] } else { [0.2868, 34.62] }, 1e-7);
            let e = law.eval(p, eps);
            let fd = |f: &dyn Fn(f64) -> f64, x: f64| (f(x + h) - f(x - h)) / (2.0 * h);
            let de = fd(&|x| law.force(p, x), eps);
            let da = fd(&|x| law.force([x, p[1]], eps), p[0]);
            let db = fd(&|x| law.force([p[0], x], eps), p[1]);
            assert!((e.d_strain - de).abs() < 1e-6 * de.abs());
            assert!((e.d_params[0] - da).abs() < 1e-6 * da.abs());
            assert!((e.d_params[1] - db).abs() < 1e-6 * db.abs());
            assert_eq!(e.force, law.force(p, eps));
        }
    }
}

//! Fit parameters with bounds and fixed values. Bounded parameters are fitted in an unbounded
//! internal coordinate (the MINUIT/lmfit transforms, with a one-sided bound scaled by the
//! start's distance to it so that small parameters are not distorted), so every solver sees an
//! unconstrained problem; fixed parameters are left out of it.

use std::borrow::Cow;

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::lm::LeastSquaresProblem;
use crate::error::{Error, Result};

/// One parameter: its start, bounds (±∞ for none) and whether it is held fixed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ParamSpec {
    /// Name, in reports.
    pub name: Cow<'static, str>,
    /// Starting value.
    pub start: f64,
    /// Lower bound (−∞ if none).
    pub lower: f64,
    /// Upper bound (+∞ if none).
    pub upper: f64,
    /// Held at its start.
    pub fixed: bool,
}

impl ParamSpec {
    /// A free, unbounded parameter.
    pub fn free(name: impl Into<Cow<'static, str>>, start: f64) -> ParamSpec {
        ParamSpec { name: name.into(), start, lower: f64::NEG_INFINITY, upper: f64::INFINITY, fixed: false }
    }

    /// The same parameter with bounds.
    pub fn bounded(mut self, lower: f64, upper: f64) -> ParamSpec {
        self.lower = lower;
        self.upper = upper;
        self
    }

    /// Scale of a one-sided transform: the start's distance to its bound.
    fn scale(&self, bound: f64) -> f64 {
        (self.start - bound).abs().max(f64::MIN_POSITIVE)
    }

    fn to_internal(&self, x: f64) -> f64 {
        match (self.lower.is_finite(), self.upper.is_finite()) {
            (false, false) => x,
            (true, false) => {
                let s = self.scale(self.lower);
                ((x - self.lower + s).powi(2) - s * s).max(0.0).sqrt()
            }
            (false, true) => {
                let s = self.scale(self.upper);
                ((self.upper - x + s).powi(2) - s * s).max(0.0).sqrt()
            }
            (true, true) => (2.0 * (x - self.lower) / (self.upper - self.lower) - 1.0).clamp(-1.0, 1.0).asin(),
        }
    }

    /// External value and dx/du at internal coordinate u.
    fn to_external(&self, u: f64) -> (f64, f64) {
        match (self.lower.is_finite(), self.upper.is_finite()) {
            (false, false) => (u, 1.0),
            (true, false) => {
                let s = self.scale(self.lower);
                let r = (u * u + s * s).sqrt();
                (self.lower - s + r, u / r)
            }
            (false, true) => {
                let s = self.scale(self.upper);
                let r = (u * u + s * s).sqrt();
                (self.upper + s - r, -u / r)
            }
            (true, true) => {
                let half = (self.upper - self.lower) / 2.0;
                (self.lower + half * (u.sin() + 1.0), half * u.cos())
            }
        }
    }
}

/// The map between a problem's parameters and the free, unbounded coordinates a solver moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameterization {
    /// Every parameter, free or fixed.
    pub specs: Vec<ParamSpec>,
    free: Vec<usize>,
}

/// Distance to a bound, relative to max(1, |bound|), below which the bound counts as active.
const ACTIVE_RTOL: f64 = 1e-8;

impl Parameterization {
    /// Checks every spec: finite start, lower < upper, the start strictly inside its bounds.
    pub fn new(specs: Vec<ParamSpec>) -> Result<Parameterization> {
        for s in &specs {
            let bad = |field: &'static str, value: f64, reason: &'static str| Error::Config {
                setting: field,
                value: format!("{} = {value}", s.name),
                reason,
            };
            if !s.start.is_finite() {
                return Err(bad("start", s.start, "must be finite"));
            }
            if s.lower.is_nan() || s.upper.is_nan() || s.lower >= s.upper {
                return Err(bad("bounds", s.lower, "need lower < upper"));
            }
            let inside = s.lower < s.start && s.start < s.upper;
            if !s.fixed && !inside {
                return Err(bad("start", s.start, "must lie strictly inside the bounds of a free parameter"));
            }
        }
        let free = (0..specs.len()).filter(|&i| !specs[i].fixed).collect();
        Ok(Parameterization { specs, free })
    }

    #[cfg(test)]
    /// Number of free parameters.
    pub(crate) fn n_free(&self) -> usize {
        self.free.len()
    }

    /// Indices of the free parameters among all.
    pub(crate) fn free_indices(&self) -> &[usize] {
        &self.free
    }

    /// Internal coordinates of the free parameters at external values `x`.
    pub fn internal(&self, x: &[f64]) -> DVector<f64> {
        DVector::from_iterator(self.free.len(), self.free.iter().map(|&i| self.specs[i].to_internal(x[i])))
    }

    /// All external values at internal coordinates u.
    fn external_values(&self, u: &DVector<f64>) -> DVector<f64> {
        let mut x = DVector::from_iterator(self.specs.len(), self.specs.iter().map(|s| s.start));
        for (k, &i) in self.free.iter().enumerate() {
            x[i] = self.specs[i].to_external(u[k]).0;
        }
        x
    }

    /// All external values at internal coordinates u, and dx/du of the free ones.
    pub fn external(&self, u: &DVector<f64>) -> (DVector<f64>, Vec<f64>) {
        let mut x = DVector::from_iterator(self.specs.len(), self.specs.iter().map(|s| s.start));
        let mut d = Vec::with_capacity(self.free.len());
        for (k, &i) in self.free.iter().enumerate() {
            let (xi, di) = self.specs[i].to_external(u[k]);
            x[i] = xi;
            d.push(di);
        }
        (x, d)
    }

    /// The same parameters with every bound dropped.
    pub(crate) fn unbounded(&self) -> Parameterization {
        let specs = self
            .specs
            .iter()
            .map(|s| ParamSpec { lower: f64::NEG_INFINITY, upper: f64::INFINITY, ..s.clone() })
            .collect();
        Parameterization { specs, free: self.free.clone() }
    }

    /// Whether any free parameter has a bound.
    pub(crate) fn has_bounds(&self) -> bool {
        self.free.iter().any(|&i| self.specs[i].lower.is_finite() || self.specs[i].upper.is_finite())
    }

    /// Whether every value lies strictly inside its bounds.
    pub(crate) fn strictly_inside(&self, x: &[f64]) -> bool {
        self.specs.iter().zip(x).all(|(s, v)| s.fixed || (s.lower < *v && *v < s.upper))
    }

    /// Names of the bounds that the values `x` sit on, e.g. `B >= 0`.
    pub fn active_bounds(&self, x: &[f64]) -> Vec<String> {
        let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= ACTIVE_RTOL * b.abs().max(1.0);
        self.free
            .iter()
            .flat_map(|&i| {
                let s = &self.specs[i];
                let mut out = Vec::new();
                if near(x[i], s.lower) {
                    out.push(format!("{} >= {}", s.name, s.lower));
                }
                if near(x[i], s.upper) {
                    out.push(format!("{} <= {}", s.name, s.upper));
                }
                out
            })
            .collect()
    }
}

/// A problem in external parameters seen through a [`Parameterization`].
#[derive(Clone, Debug)]
pub(crate) struct Bounded<O> {
    /// The problem in all parameters.
    pub problem: O,
    /// Which are free, and their bounds.
    pub params: Parameterization,
}

impl<O: LeastSquaresProblem> Operator for Bounded<O> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, u: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        self.problem.apply(&self.params.external_values(u))
    }
}

impl<O: LeastSquaresProblem> Jacobian for Bounded<O> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, u: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let (x, d) = self.params.external(u);
        let full = self.problem.jacobian(&x)?;
        let free = self.params.free_indices();
        Ok(DMatrix::from_fn(full.nrows(), free.len(), |r, k| full[(r, free[k])] * d[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_round_trip_and_differentiate() {
        for spec in [
            ParamSpec::free("a", 2.5),
            ParamSpec::free("b", 2.5).bounded(0.0, f64::INFINITY),
            ParamSpec::free("c", 2.5).bounded(f64::NEG_INFINITY, 4.0),
            ParamSpec::free("d", 2.5).bounded(-1.0, 4.0),
        ] {
            let u = spec.to_internal(2.5);
            let (x, dx) = spec.to_external(u);
            assert!((x - 2.5).abs() < 1e-14, "{}: {x}", spec.name);
            let h = 1e-6;
            let fd = (spec.to_external(u + h).0 - spec.to_external(u - h).0) / (2.0 * h);
            assert!((dx - fd).abs() < 1e-8, "{}", spec.name);
        }
    }

    #[test]
    fn fixed_parameters_keep_their_value_and_bad_specs_are_refused() {
        let mut fixed = ParamSpec::free("B", 34.62);
        fixed.fixed = true;
        let p = Parameterization::new(vec![ParamSpec::free("A", 0.3).bounded(0.0, f64::INFINITY), fixed]).unwrap();
        assert_eq!(p.n_free(), 1);
        let (x, _) = p.external(&p.internal(&[0.3, 34.62]));
        assert!((x[0] - 0.3).abs() < 1e-15 && x[1] == 34.62);
        assert!(Parameterization::new(vec![ParamSpec::free("A", 0.0).bounded(0.0, 1.0)]).is_err());
        assert!(Parameterization::new(vec![ParamSpec::free("A", 0.5).bounded(1.0, 0.0)]).is_err());
        assert_eq!(p.active_bounds(&[1e-12, 34.62]), vec!["A >= 0".to_string()]);
    }
}

//! Forward-mode automatic differentiation: a dual number carries a value and its gradient, so a
//! model written once over [`Real`] gives exact Jacobians (no finite differences).
//!
//! Kept because it measurably pays where it is used, the certification on NIST StRD and MGH
//! (`talus selftest`): with exact Jacobians all 54 NIST runs certify (mean 9.3 digits in the
//! parameters, min 6.4; standard deviations mean 9.3, min 6.4) and 21/21 MGH problems reach
//! their minimum; with MINPACK-style forward differences (h = √ε·|x|) in their place, on the
//! same solver, 45/54 NIST runs pass (parameters mean 7.8 digits, min 4.7; standard
//! deviations mean 6.6, min 4.0) and 20/21 MGH problems. Measured 2026-12-16.
//!
//! Not num-dual: its 0.16 needs nalgebra 0.35 where talus is on 0.34 (two nalgebras in one
//! build) and brings 6 crates new to talus (glam, simba 0.10, wide among them; cargo tree,
//! 2026-12-23), for the value-and-gradient type these 317 lines are.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Most parameters a dual number differentiates with respect to.
pub(crate) const MAX_PARAMS: usize = 12;

/// A scalar that models are written over: `f64` for values, [`Dual`] for Jacobians.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant.
    fn c(v: f64) -> Self;
    /// The value, without derivatives.
    fn value(self) -> f64;
    /// eˣ.
    fn exp(self) -> Self;
    /// ln x.
    fn ln(self) -> Self;
    /// √x.
    fn sqrt(self) -> Self;
    /// sin x.
    fn sin(self) -> Self;
    /// cos x.
    fn cos(self) -> Self;
    /// atan x.
    fn atan(self) -> Self;
    /// self^p for a constant exponent p.
    fn powf(self, p: f64) -> Self;
    /// xⁿ for an integer n.
    fn powi(self, n: i32) -> Self;
    /// eˣ − 1, accurate near 0.
    fn exp_m1(self) -> Self;
    /// |x| (its derivative is sign(x), +1 at 0).
    fn abs(self) -> Self;
    /// atan2(self, x), the angle of the point (x, self).
    fn atan2(self, x: Self) -> Self;
    /// √(self² + y²) without overflow.
    fn hypot(self, y: Self) -> Self;
}

impl Real for f64 {
    fn c(v: f64) -> Self {
        v
    }
    fn value(self) -> f64 {
        self
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn exp_m1(self) -> Self {
        f64::exp_m1(self)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn hypot(self, y: Self) -> Self {
        f64::hypot(self, y)
    }
}

/// A value with its gradient with respect to N parameters (by default `MAX_PARAMS`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize = MAX_PARAMS> {
    /// The value.
    pub v: f64,
    /// Its derivatives by each parameter.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// Parameter `k` with value `v`: its gradient is the k-th unit vector.
    pub fn variable(v: f64, k: usize) -> Dual<N> {
        let mut d = [0.0; N];
        d[k] = 1.0;
        Dual { v, d }
    }

    /// A value with a given gradient (a tangent carried in from an earlier stage).
    pub(crate) fn with_gradient(v: f64, d: [f64; N]) -> Dual<N> {
        Dual { v, d }
    }

    /// Chain rule for a unary function with value f and derivative df at self.
    fn chain(self, f: f64, df: f64) -> Dual<N> {
        Dual { v: f, d: self.d.map(|x| x * df) }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Dual<N>;
    fn add(self, o: Dual<N>) -> Dual<N> {
        Dual { v: self.v + o.v, d: std::array::from_fn(|k| self.d[k] + o.d[k]) }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Dual<N>;
    fn sub(self, o: Dual<N>) -> Dual<N> {
        Dual { v: self.v - o.v, d: std::array::from_fn(|k| self.d[k] - o.d[k]) }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Dual<N>;
    // The product rule adds; clippy cannot know.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Dual<N>) -> Dual<N> {
        Dual { v: self.v * o.v, d: std::array::from_fn(|k| self.d[k] * o.v + self.v * o.d[k]) }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Dual<N>;
    // The quotient rule subtracts; clippy cannot know.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Dual<N>) -> Dual<N> {
        let q = self.v / o.v;
        Dual { v: q, d: std::array::from_fn(|k| (self.d[k] - q * o.d[k]) / o.v) }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Dual<N>;
    fn neg(self) -> Dual<N> {
        Dual { v: -self.v, d: self.d.map(|x| -x) }
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Dual<N>;
    fn add(self, o: f64) -> Dual<N> {
        Dual { v: self.v + o, d: self.d }
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Dual<N>;
    fn sub(self, o: f64) -> Dual<N> {
        Dual { v: self.v - o, d: self.d }
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Dual<N>;
    fn mul(self, o: f64) -> Dual<N> {
        Dual { v: self.v * o, d: self.d.map(|x| x * o) }
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Dual<N>;
    fn div(self, o: f64) -> Dual<N> {
        Dual { v: self.v / o, d: self.d.map(|x| x / o) }
    }
}

impl<const N: usize> Real for Dual<N> {
    fn c(v: f64) -> Self {
        Dual { v, d: [0.0; N] }
    }
    fn value(self) -> f64 {
        self.v
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn atan(self) -> Self {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    fn powf(self, p: f64) -> Self {
        self.chain(self.v.powf(p), p * self.v.powf(p - 1.0))
    }
    fn powi(self, n: i32) -> Self {
        self.chain(self.v.powi(n), n as f64 * self.v.powi(n - 1))
    }
    fn exp_m1(self) -> Self {
        self.chain(self.v.exp_m1(), self.v.exp())
    }
    fn abs(self) -> Self {
        self.chain(self.v.abs(), if self.v < 0.0 { -1.0 } else { 1.0 })
    }
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy − y dx) / (x² + y²).
        let r2 = self.v * self.v + x.v * x.v;
        Dual { v: self.v.atan2(x.v), d: std::array::from_fn(|k| (x.v * self.d[k] - self.v * x.d[k]) / r2) }
    }
    fn hypot(self, y: Self) -> Self {
        let h = self.v.hypot(y.v);
        Dual { v: h, d: std::array::from_fn(|k| (self.v * self.d[k] + y.v * y.d[k]) / h) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<T: Real>(x: T, y: T) -> T {
        (x * y).exp() / (y.sqrt() + 1.0) - x.atan() * y.ln()
            + (x - 2.0).powi(3)
            + y.sin() * x.cos()
            + x.powf(1.5)
            + (x - y).exp_m1()
            + (x - y).abs()
            + y.atan2(x - 3.0)
            + x.hypot(y * 2.0)
    }

    #[test]
    fn gradient_matches_central_differences() {
        let (x, y) = (0.7, 1.9);
        let g = f(Dual::<2>::variable(x, 0), Dual::<2>::variable(y, 1));
        assert_eq!(g.v, f(x, y));
        let h = 1e-6;
        let fx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
        let fy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
        assert!((g.d[0] - fx).abs() < 1e-8 && (g.d[1] - fy).abs() < 1e-8, "{:?} vs {fx} {fy}", g.d);
    }
}

/// Residuals written once over [`Real`]; [`AutoDiff`] turns them into an argmin problem with
/// an exact Jacobian.
pub trait Residuals {
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Number of residuals.
    fn n_residuals(&self) -> usize;
    /// Writes the residuals at x into `out` (length [`Residuals::n_residuals`]).
    fn eval<T: Real>(&self, x: &[T], out: &mut [T]);
}

/// A [`Residuals`] as an argmin problem: values in f64, Jacobian by forward-mode AD.
#[derive(Clone, Debug)]
pub struct AutoDiff<R>(pub R);

impl<R: Residuals> argmin::core::Operator for AutoDiff<R> {
    type Param = nalgebra::DVector<f64>;
    type Output = nalgebra::DVector<f64>;

    fn apply(&self, x: &Self::Param) -> Result<Self::Output, argmin::core::Error> {
        let mut out = vec![0.0; self.0.n_residuals()];
        self.0.eval(x.as_slice(), &mut out);
        Ok(nalgebra::DVector::from_vec(out))
    }
}

impl<R: Residuals> argmin::core::Jacobian for AutoDiff<R> {
    type Param = nalgebra::DVector<f64>;
    type Jacobian = nalgebra::DMatrix<f64>;

    fn jacobian(&self, x: &Self::Param) -> Result<Self::Jacobian, argmin::core::Error> {
        let n = self.0.n_params();
        if n > MAX_PARAMS {
            return Err(argmin::core::Error::msg(format!("{n} parameters; dual numbers carry at most {MAX_PARAMS}")));
        }
        let xs: Vec<Dual> = (0..n).map(|k| Dual::variable(x[k], k)).collect();
        let mut out = vec![Dual::c(0.0); self.0.n_residuals()];
        self.0.eval(&xs, &mut out);
        Ok(nalgebra::DMatrix::from_fn(out.len(), n, |i, k| out[i].d[k]))
    }
}

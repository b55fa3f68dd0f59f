//! A value with its derivatives by a run's parameters, as the exact sensitivities carry it from
//! stage to stage (fits, equilibria, outputs); with no parameters, a plain value, so that an
//! output is written once for its value and its derivative.

use nalgebra::RowDVector;

/// A value with its derivatives by every parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Tangent {
    /// The value.
    pub v: f64,
    /// Its derivative by each parameter.
    pub d: RowDVector<f64>,
}

impl Tangent {
    /// A value that no parameter moves.
    pub fn constant(v: f64, n: usize) -> Tangent {
        Tangent { v, d: RowDVector::zeros(n) }
    }

    /// c · self.
    pub fn scale(&self, c: f64) -> Tangent {
        Tangent { v: c * self.v, d: &self.d * c }
    }

    /// self + other.
    pub fn add(&self, other: &Tangent) -> Tangent {
        Tangent { v: self.v + other.v, d: &self.d + &other.d }
    }

    /// self / other (the quotient rule).
    pub fn ratio(&self, other: &Tangent) -> Tangent {
        let v = self.v / other.v;
        Tangent { v, d: (&self.d - &other.d * v) / other.v }
    }

    /// |self| (derivative sign(v), +1 at 0).
    pub fn abs(&self) -> Tangent {
        self.scale(if self.v < 0.0 { -1.0 } else { 1.0 }).with_value(self.v.abs())
    }

    /// Its number of parameters.
    pub fn n(&self) -> usize {
        self.d.len()
    }

    fn with_value(mut self, v: f64) -> Tangent {
        self.v = v;
        self
    }
}

/// The derivatives of one element's numbers (a cable's attachments, slack length and law
/// parameters; a contact pair's centres, radii and stiffness) by n parameters, row-major: number
/// k's derivatives are `d[k * n..(k + 1) * n]`.
#[derive(Clone, Debug, PartialEq)]
pub struct NumberTangents {
    /// numbers × n, row-major.
    pub d: Vec<f64>,
    /// Parameters.
    pub n: usize,
}

impl NumberTangents {
    /// Number k's derivatives.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.d[k * self.n..(k + 1) * self.n]
    }

    /// Adds Σ_k `partials[k]` · (number k's derivatives) to `out`: the chain rule from a value's
    /// partial derivatives by the element's numbers to its derivatives by the parameters.
    pub(crate) fn chain_into(&self, partials: &[f64], out: &mut [f64]) {
        for (k, &p) in partials.iter().enumerate().filter(|(_, p)| **p != 0.0) {
            for (o, z) in out.iter_mut().zip(self.row(k)) {
                *o += p * z;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values() {
        let a = Tangent { v: -2.0, d: RowDVector::from_row_slice(&[1.0, -3.0]) };
        let b = Tangent { v: 0.5, d: RowDVector::from_row_slice(&[2.0, 4.0]) };
        assert_eq!(a.add(&b).d, RowDVector::from_row_slice(&[3.0, 1.0]));
        assert_eq!(a.scale(2.0).v, -4.0);
        assert_eq!((a.abs().v, a.abs().d[1]), (2.0, 3.0));
        assert_eq!(Tangent::constant(7.0, 0).n(), 0);
    }
}

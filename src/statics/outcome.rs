//! What a solve of the statics ends with: an accepted equilibrium and how it was reached, or
//! a failure with its reason. A leaf of the statics: the Newton solver
//! ([`super::equilibrium`]), the reduced problem at an angle ([`super::angle`]) and the scan
//! ([`super::bracket`]) all return these, and none of them imports another for them.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// How an equilibrium was reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Damped Newton on Eq. (19) from the predictor.
    Newton,
    /// Newton could not be used; the reduced moment's root was scanned for and bracketed.
    Bracketing,
    /// Angle control: the forces balanced at a prescribed rotation.
    Balance,
    /// Spatial statics: load continuation could not reach the load; the damped motion of
    /// pseudo-transient continuation did ([`crate::spatial::relax`]).
    Relaxation,
}

impl Method {
    /// The name written in tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Newton => "newton",
            Method::Bracketing => "bracketing",
            Method::Balance => "balance",
            Method::Relaxation => "relaxation",
        }
    }
}

/// Why a load has no accepted equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum FailureReason {
    /// No pose within a full turn of the TCS balances the load: the reduced moment never
    /// reaches it.
    NoEquilibrium,
    /// The reduced moment jumps across the load (a law with a jump at slack, such as
    /// `literal`): no pose balances it to the tolerance.
    Discontinuity,
    /// The iteration budget ran out before the residual fell below the tolerance.
    BudgetExhausted,
    /// The line search found no descent (Newton's tangent is singular or misleading).
    Stalled,
    /// The forces are so large (thousands of newtons) that their rounding in double precision
    /// exceeds the absolute tolerance: no pose can be shown to balance to 1e-10.
    Precision,
    /// The model's forces are not finite at the poses tried (a law overflowing, degenerate
    /// geometry).
    NonFinite,
    /// The branch has no equilibrium to start from (its neutral pose was not accepted).
    Unreached,
    /// Newton reached an equilibrium off the followed branch (unstable, turned against the
    /// load or beyond 0.5 rad) and the scan was switched off.
    LeftBranch,
}

impl FailureReason {
    /// The name written in tables and summaries.
    pub fn name(self) -> &'static str {
        match self {
            FailureReason::NoEquilibrium => "no-equilibrium",
            FailureReason::Discontinuity => "discontinuity",
            FailureReason::BudgetExhausted => "budget-exhausted",
            FailureReason::Stalled => "stalled",
            FailureReason::Precision => "precision",
            FailureReason::NonFinite => "non-finite",
            FailureReason::Unreached => "unreached",
            FailureReason::LeftBranch => "left-branch",
        }
    }

    /// What the name means, for error messages.
    fn explain(self) -> &'static str {
        match self {
            FailureReason::NoEquilibrium => "no pose within a full turn balances this moment",
            FailureReason::Discontinuity => "the joint's moment jumps across this load: a law with a jump at slack",
            FailureReason::BudgetExhausted => "the iteration budget ran out",
            FailureReason::Stalled => "the line search found no descent",
            FailureReason::Precision => "the forces' rounding exceeds the absolute tolerance of 1e-10",
            FailureReason::NonFinite => "the model's forces are not finite at the poses tried",
            FailureReason::Unreached => "no accepted equilibrium to start this branch from",
            FailureReason::LeftBranch => "Newton left the followed branch and the scan is off",
        }
    }
}

impl std::fmt::Display for FailureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.name(), self.explain())
    }
}

/// An accepted equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// The pose (θ \[rad\], px, py \[mm\]).
    pub q: Vector3<f64>,
    /// Residual loads there (ΣFx, ΣFy \[N\], ΣM \[N·mm\]).
    pub residual: Vector3<f64>,
    /// Jacobian at q: the tangent stiffness for the next load step's predictor.
    pub jacobian: Matrix3<f64>,
    /// Newton iterations.
    pub iterations: u32,
    /// Model evaluations.
    pub evaluations: u32,
    /// How it was found.
    pub method: Method,
}

/// A solve that did not reach the threshold, with the best point it found (never a result)
/// and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    /// The best pose found; not an equilibrium.
    pub best_q: Vector3<f64>,
    /// |ΣFx| + |ΣFy| + |ΣM| there.
    pub best_residual_l1: f64,
    /// Newton iterations spent.
    pub iterations: u32,
    /// Model evaluations spent.
    pub evaluations: u32,
    /// Why no equilibrium was accepted.
    pub reason: FailureReason,
}

//! A planar cable standing for one ligament (Eqs. 3–9): tension-only, attached to both segments.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use super::law::Law;
use super::span::Span;
use crate::error::{Error, Result};
use crate::geometry::atlas::MIN_SLACK_LENGTH_MM;
use crate::geometry::pose::Pose;

/// One cable of the planar model.
#[derive(Clone, Debug, PartialEq)]
pub struct Cable {
    /// The ligament it stands for.
    pub name: String,
    /// Attachment on the TFS, a_i \[mm\].
    pub tfs: Vector2<f64>,
    /// Attachment on the TCS in its own frame, b_i^TCS \[mm\].
    pub tcs: Vector2<f64>,
    /// Slack length at neutral \[mm\] (Eq. 7).
    pub slack_length: f64,
    /// The ligament law.
    pub law: Law,
    /// Planar stiffness [A, B].
    pub params: [f64; 2],
}

/// What a cable does at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableState {
    /// Length \[mm\].
    pub length: f64,
    /// Strain (length − slack) / slack (Eq. 7).
    pub strain: f64,
    /// Force magnitude \[N\], zero when slack.
    pub force: f64,
    /// (Fx, Fy, M) on the TCS [N, N, N·mm].
    pub load: Vector3<f64>,
}

impl Cable {
    /// A cable whose slack length is its length at neutral. Err on non-finite attachments, a
    /// degenerate slack length (< `MIN_SLACK_LENGTH_MM`) or A, B not finite and > 0.
    pub fn new(name: &str, tfs: Vector2<f64>, tcs: Vector2<f64>, law: Law, params: [f64; 2]) -> Result<Cable> {
        let bad = |field: &str, value: String, reason: &str| {
            Error::invalid("Cable::new", &format!("cable {name:?}"), field, value, reason)
        };
        for (field, v) in [("tfs", tfs), ("tcs", tcs)] {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(bad(field, format!("{:?}", [v.x, v.y]), "must be finite [mm]"));
            }
        }
        let slack_length = (tcs - tfs).norm();
        if slack_length < MIN_SLACK_LENGTH_MM {
            return Err(bad(
                "tcs",
                format!("{:?}", [tcs.x, tcs.y]),
                &format!("slack length {slack_length:e} mm is degenerate (need >= {MIN_SLACK_LENGTH_MM} mm)"),
            ));
        }
        for (field, v) in [("A", params[0]), ("B", params[1])] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, v.to_string(), "must be finite and > 0"));
            }
        }
        Ok(Cable { name: name.to_string(), tfs, tcs, slack_length, law, params })
    }

    fn span(&self, pose: &Pose, rotation: &Matrix2<f64>) -> Span {
        Span::new(&self.tfs, &self.tcs, pose, rotation)
    }

    /// Length, strain, force and load at a pose, with `rotation` = R(θ) computed once per pose.
    pub fn state(&self, pose: &Pose, rotation: &Matrix2<f64>) -> CableState {
        let span = self.span(pose, rotation);
        let strain = (span.length - self.slack_length) / self.slack_length;
        let force = self.law.force(self.params, strain);
        CableState { length: span.length, strain, force, load: span.load(force) }
    }

    /// Strain energy \[N·mm\]: slack length times the law's energy per unit length.
    pub fn energy(&self, pose: &Pose, rotation: &Matrix2<f64>) -> f64 {
        let span = self.span(pose, rotation);
        let strain = (span.length - self.slack_length) / self.slack_length;
        self.slack_length * self.law.energy(self.params, strain)
    }

    /// Adds this cable's load and its Jacobian in q to the running sums; a slack cable adds
    /// nothing and costs no `exp`. At exactly zero strain the stiffness is the law's right
    /// derivative (loading out of slack) when `taut_at_kink`, else zero (the slack side).
    #[inline]
    pub fn accumulate(
        &self,
        pose: &Pose,
        rotation: &Matrix2<f64>,
        taut_at_kink: bool,
        load: &mut Vector3<f64>,
        jac: &mut Matrix3<f64>,
    ) {
        let span = self.span(pose, rotation);
        let strain = (span.length - self.slack_length) / self.slack_length;
        if strain < 0.0 || (strain == 0.0 && !taut_at_kink) {
            return;
        }
        let e = self.law.eval(self.params, strain);
        *load += span.load(e.force);
        span.add_load_jacobian(e.force, e.d_strain / self.slack_length, jac);
    }
}

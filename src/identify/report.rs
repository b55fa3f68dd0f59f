//! What an identification reports (identify.json): the identified values, each target against
//! the atlas and the identified atlas, the identifiability, the termination.

use serde::{Deserialize, Serialize};

use super::profile;
use crate::experiment::sensitivity::DerivativeMethod;
use crate::io::stamp::{Layout, Stamp};
use crate::solver::driver::Termination;

/// One identified parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct IdentifiedParameter {
    /// The parameter path.
    pub name: String,
    /// Its atlas value.
    pub atlas: f64,
    /// Its identified value.
    pub identified: f64,
    /// identified − atlas.
    pub shift: f64,
    /// The bound of the shift.
    pub bound: f64,
    /// Whether the shift ends on its bound.
    pub at_bound: bool,
    /// Its standard deviation under the Laplace approximation of the posterior at the
    /// identified point, √((JᵀJ)⁻¹)ᵢᵢ over every residual (targets and priors), each residual
    /// read as one standard deviation: meaningful where each target's `scale` is its
    /// uncertainty and each `prior_sigma` an anatomical one. None where JᵀJ is singular
    /// (a direction neither the targets nor a prior determine).
    pub posterior_sd: Option<f64>,
}

/// One target against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TargetOutcome {
    /// The output, or the curve point (`sim2.theta_deg_at.M`).
    pub output: String,
    /// Its target value.
    pub target: f64,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// (atlas − target) / target.
    pub atlas_relative_difference: Option<f64>,
    /// (identified − target) / target.
    pub identified_relative_difference: f64,
}

/// One constraint against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ConstraintOutcome {
    /// The output.
    pub output: String,
    /// Its least allowed value (None: unbounded below).
    pub min: Option<f64>,
    /// Its largest allowed value (None: unbounded above).
    pub max: Option<f64>,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// Whether the identified value is within [min, max].
    pub satisfied: bool,
}

/// One anatomical prior against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AnatomyOutcome {
    /// The output (`length_3d.CF`, `sim2.length_change_plantar.CF`).
    pub output: String,
    /// The prior's mean.
    pub mean: f64,
    /// The prior's SD.
    pub sd: f64,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// (identified − mean) / SD.
    pub z: f64,
}

/// What the targets determine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Identifiability {
    /// Singular values of the scaled sensitivity matrix of the targets (prior rows left out).
    pub singular_values: Vec<f64>,
    /// Directions the targets leave undetermined (singular value below 1e-3 of the largest, or
    /// more parameters than targets): each as its largest components.
    pub undetermined: Vec<Vec<(String, f64)>>,
}

/// The layout of identify.json.
pub const LAYOUT: Layout = Layout { name: "identify", version: 1 };

/// The report of an identification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct IdentifyReport {
    /// Its layout ([`LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The identification's name.
    pub name: String,
    /// The experiment file.
    pub experiment: String,
    /// Every parameter, atlas and identified.
    pub parameters: Vec<IdentifiedParameter>,
    /// Every target, atlas and identified.
    pub targets: Vec<TargetOutcome>,
    /// Every constraint, atlas and identified.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<ConstraintOutcome>,
    /// Every anatomical prior, atlas and identified.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub anatomy: Vec<AnatomyOutcome>,
    /// ½‖r‖² at the atlas.
    pub objective_start: f64,
    /// ½‖r‖² at the identified atlas.
    pub objective_end: f64,
    /// RMS over the scalar targets of the relative difference, with the starting atlas.
    pub rms_relative_atlas: Option<f64>,
    /// The same with the identified atlas.
    pub rms_relative_identified: f64,
    /// What the targets determine.
    pub identifiability: Identifiability,
    /// The Laplace posterior covariance of the parameters [parameter units²], rows and
    /// columns in the order of `parameters`; None where `posterior_sd` is.
    #[serde(default)]
    pub posterior_covariance: Option<Vec<Vec<f64>>>,
    /// Profiles of the objective along the least determined directions (`profiles`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub profiles: Vec<profile::Profile>,
    /// Why the outer solver stopped.
    pub termination: Termination,
    /// How the outer solver's sensitivities were computed: `exact` (dual numbers through the
    /// fits and the planar and 6-DOF equilibria) or `finite-differences`; None for a solver that
    /// reads none (Nelder–Mead).
    #[serde(default)]
    pub sensitivities: Option<DerivativeMethod>,
    /// Outer iterations.
    pub iterations: u64,
    /// Objective evaluations.
    pub evaluations: u64,
    /// Runs of the whole pipeline, finite differences included.
    pub pipeline_runs: u64,
    /// Starts run.
    pub starts: usize,
    /// Wall time \[s\].
    pub seconds: f64,
    /// The identified atlas's file in the output folder (`identified_atlas.toml`); None when the
    /// outer solver did not converge: no atlas is written from such a fit.
    pub atlas_file: Option<String>,
    /// Where it was copied as well (`write_atlas`), if the file asks and the outer solver
    /// converged.
    #[serde(default)]
    pub copied_to: Option<String>,
}

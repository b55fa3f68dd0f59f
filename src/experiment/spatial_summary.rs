//! What the spatial sweeps show (spatial/summary.json): per sweep its ranges, failures and
//! ligament loads; per sectioning sequence the laxity and load share after each cut; and the
//! planar reduction measured under rotation: how far the free sagittal sweep leaves the plane,
//! and how its ligament forces differ from the planar model's and the 3D-cable parent's.

use serde::{Deserialize, Serialize};

use super::reduction::ParentSweep;
use super::spatial::{cut_label, Dof, SpatialCase, LAYOUT};
use super::summary::FailedStep;
use super::{Experiment, ExperimentResult};
use crate::equilibrium::FailureReason;
use crate::io::stamp::Stamp;
use crate::spatial::pose::{anatomical_deg, CONVENTION};
use crate::spatial::sweep::{Axis, SpatialPoint};
use crate::statics::sweep::Control;

/// One ligament over one spatial sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpatialLigamentSummary {
    /// The ligament.
    pub name: String,
    /// Peak force over the accepted steps \[N\].
    pub peak_force_n: f64,
    /// The moment at which it peaks [N·m].
    pub peak_force_at_nm: f64,
    /// Force at the last moment \[N\] (None if that step failed).
    pub force_at_end_n: Option<f64>,
    /// Its share of the summed ligament force at the last moment (None if none pulls).
    pub share_at_end: Option<f64>,
    /// Strain at the first and last moment.
    pub strain_at_start: Option<f64>,
    /// Strain at the last moment.
    pub strain_at_end: Option<f64>,
}

/// One spatial sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpatialCaseSummary {
    /// Its file stem (spatial/NAME.csv).
    pub name: String,
    /// The `[[spatial]]` entry it expands.
    pub entry: String,
    /// The axis of the moments.
    pub axis: Axis,
    /// The prescribed plantarflexion \[deg\], if any.
    pub plantarflexion_deg: Option<f64>,
    /// Axial compression \[N\].
    pub axial_n: f64,
    /// The ligaments cut.
    pub cut: Vec<String>,
    /// Free coordinates.
    pub dof: Dof,
    /// Moments prescribed.
    pub steps: usize,
    /// The first and last moment [N·m].
    pub from_nm: f64,
    /// The last moment \[N·m\].
    pub to_nm: f64,
    /// The anatomical angles (plantarflexion, inversion, internal rotation) \[deg\] at the
    /// first moment (None if it failed).
    pub angles_at_start_deg: Option<[f64; 3]>,
    /// The same at the last moment.
    pub angles_at_end_deg: Option<[f64; 3]>,
    /// Steps not accepted.
    pub failed: Vec<FailedStep>,
    /// Accepted steps whose stiffness's symmetric part is not positive definite.
    pub unstable_steps: usize,
    /// Per ligament that is not cut.
    pub ligaments: Vec<SpatialLigamentSummary>,
}

/// One step of a sectioning sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SectioningStep {
    /// The cut set (`intact`, `ATF`, `ATF+CF`…).
    pub cut: String,
    /// The angle about the sweep's axis at its last moment \[deg\] (None if it failed).
    pub angle_at_end_deg: Option<f64>,
    /// Its change from the sequence's first set \[deg\].
    pub change_deg: Option<f64>,
    /// The remaining ligaments' shares of their summed force at the last moment.
    pub shares: Vec<(String, f64)>,
}

/// A sectioning sequence at one prescribed angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Sectioning {
    /// The `[[spatial]]` entry.
    pub entry: String,
    /// The axis of the moments.
    pub axis: Axis,
    /// The prescribed plantarflexion \[deg\], if any.
    pub plantarflexion_deg: Option<f64>,
    /// The last moment, where laxity is read [N·m].
    pub at_nm: f64,
    /// One per cut set, in the sequence's order.
    pub steps: Vec<SectioningStep>,
}

/// One ligament of the reduction's comparison: its sagittal force (the calibration's target
/// measure, |(Fx, Fy)|) in the free 6-DOF sweep, in the planar sweep and in the 3D-cable parent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ReductionLigament {
    /// The ligament.
    pub name: String,
    /// Largest |6-DOF − parent| over the steps accepted by both \[N\].
    pub max_change_vs_parent_n: f64,
    /// Largest |6-DOF − planar| over the steps accepted by both \[N\].
    pub max_change_vs_planar_n: f64,
    /// At the last moment: 6-DOF, parent, planar \[N\].
    pub at_end_n: [Option<f64>; 3],
}

/// The planar reduction under rotation: a free sagittal spatial sweep against the planar
/// simulation of the same moments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ReductionRow {
    /// The spatial sweep.
    pub spatial: String,
    /// The planar simulation.
    pub planar: String,
    /// Steps accepted in both.
    pub steps: usize,
    /// Largest |inversion| over the sweep \[deg\].
    pub max_abs_inversion_deg: f64,
    /// Largest |internal rotation| \[deg\].
    pub max_abs_internal_rotation_deg: f64,
    /// Largest |tz| \[mm\].
    pub max_abs_tz_mm: f64,
    /// Largest |plantarflexion (6-DOF) − θ (parent)| \[deg\].
    pub max_plantarflexion_change_deg: f64,
    /// Per ligament.
    pub ligaments: Vec<ReductionLigament>,
}

/// spatial/summary.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpatialSummary {
    /// Its layout and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The experiment.
    pub experiment: String,
    /// The atlas file.
    pub atlas: String,
    /// The ligament law.
    pub law: String,
    /// The anatomical angles' convention.
    pub convention: String,
    /// One per sweep.
    pub cases: Vec<SpatialCaseSummary>,
    /// One per sectioning sequence and prescribed angle.
    pub sectioning: Vec<Sectioning>,
    /// The planar reduction under rotation, where the experiment has a planar simulation of
    /// a free sagittal sweep's moments.
    pub reduction: Vec<ReductionRow>,
}

fn angles(p: &SpatialPoint, left: bool) -> Option<[f64; 3]> {
    p.pose().map(|pose| anatomical_deg(&pose, left))
}

fn shares(case: &SpatialCase, p: &SpatialPoint) -> Vec<(String, f64)> {
    let Some(pose) = p.pose() else { return Vec::new() };
    let state = case.model.state(&pose);
    let total: f64 = state.cables.iter().map(|c| c.force).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    case.model.cables.iter().zip(&state.cables).map(|(c, s)| (c.name.clone(), s.force / total)).collect()
}

fn summarize(case: &SpatialCase, spec: &super::spatial::SpatialSpec, left: bool) -> SpatialCaseSummary {
    let points = &case.sweep.points;
    let (first, last) = (&points[0], &points[points.len() - 1]);
    let states: Vec<_> = points.iter().map(|p| p.pose().map(|pose| case.model.state(&pose))).collect();
    let end_shares = shares(case, last);
    let ligaments = case
        .model
        .cables
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let (peak, at) = points
                .iter()
                .zip(&states)
                .filter_map(|(p, s)| s.as_ref().map(|s| (s.cables[k].force, p.prescribed_nm)))
                .fold((f64::NAN, f64::NAN), |best, v| if best.0.is_nan() || v.0 > best.0 { v } else { best });
            let strain = |i: usize| states[i].as_ref().map(|s| s.cables[k].strain);
            SpatialLigamentSummary {
                name: c.name.clone(),
                peak_force_n: peak,
                peak_force_at_nm: at,
                force_at_end_n: states[points.len() - 1].as_ref().map(|s| s.cables[k].force),
                share_at_end: end_shares.get(k).map(|s| s.1),
                strain_at_start: strain(0),
                strain_at_end: strain(points.len() - 1),
            }
        })
        .collect();
    SpatialCaseSummary {
        name: case.name.clone(),
        entry: case.entry.clone(),
        axis: spec.axis,
        plantarflexion_deg: case.plantarflexion_deg,
        axial_n: spec.axial_n,
        cut: case.cut.clone(),
        dof: spec.dof,
        steps: points.len(),
        from_nm: first.prescribed_nm,
        to_nm: last.prescribed_nm,
        angles_at_start_deg: angles(first, left),
        angles_at_end_deg: angles(last, left),
        failed: points
            .iter()
            .filter(|p| !p.accepted)
            .map(|p| FailedStep { at: p.prescribed_nm, reason: p.reason.unwrap_or(FailureReason::Unreached) })
            .collect(),
        unstable_steps: points
            .iter()
            .filter(|p| case.sweep.stability(p).is_some_and(|s| !s.1) && p.x != nalgebra::Vector6::zeros())
            .count(),
        ligaments,
    }
}

fn sectioning(cases: &[SpatialCase], spec: &super::spatial::SpatialSpec, left: bool) -> Vec<Sectioning> {
    if spec.sections.is_empty() {
        return Vec::new();
    }
    let ours: Vec<&SpatialCase> = cases.iter().filter(|c| c.entry == spec.name).collect();
    let mut angles_seen: Vec<Option<f64>> = Vec::new();
    for c in &ours {
        if !angles_seen.contains(&c.plantarflexion_deg) {
            angles_seen.push(c.plantarflexion_deg);
        }
    }
    let axis = spec.axis.angle_index();
    angles_seen
        .into_iter()
        .map(|pf| {
            let seq: Vec<&&SpatialCase> = ours.iter().filter(|c| c.plantarflexion_deg == pf).collect();
            let end = |c: &SpatialCase| angles(&c.sweep.points[c.sweep.points.len() - 1], left).map(|a| a[axis]);
            let first = seq.first().and_then(|c| end(c));
            Sectioning {
                entry: spec.name.clone(),
                axis: spec.axis,
                plantarflexion_deg: pf,
                at_nm: spec.to_nm,
                steps: seq
                    .iter()
                    .map(|c| {
                        let a = end(c);
                        SectioningStep {
                            cut: cut_label(&c.cut),
                            angle_at_end_deg: a,
                            change_deg: a.zip(first).map(|(a, f)| a - f),
                            shares: shares(c, &c.sweep.points[c.sweep.points.len() - 1]),
                        }
                    })
                    .collect(),
            }
        })
        .collect()
}

/// The reduction's comparison of a free, intact, unloaded sagittal spatial sweep with a
/// planar moment simulation of the same moments on the unmodified atlas, and its parent.
fn reduction(
    case: &SpatialCase,
    spec: &super::spatial::SpatialSpec,
    planar: &ExperimentResult,
    parents: &[ParentSweep],
    left: bool,
) -> Option<ReductionRow> {
    let free_sagittal = spec.axis == Axis::Plantarflexion
        && spec.dof == Dof::Six
        && case.plantarflexion_deg.is_none()
        && spec.axial_n == 0.0
        && case.cut.is_empty();
    if !free_sagittal {
        return None;
    }
    let moments: Vec<f64> = case.sweep.points.iter().map(|p| p.prescribed_nm).collect();
    let sim = planar.simulations.iter().find(|s| {
        s.sweep.control == Control::Moment
            && planar.calibrations[s.calibration].label == "base"
            && s.sweep.points.iter().map(|p| p.prescribed).eq(moments.iter().copied())
    })?;
    let parent = parents.iter().find(|p| p.simulation == sim.spec.name)?;
    let mut row = ReductionRow {
        spatial: case.name.clone(),
        planar: sim.spec.name.clone(),
        steps: 0,
        max_abs_inversion_deg: 0.0,
        max_abs_internal_rotation_deg: 0.0,
        max_abs_tz_mm: 0.0,
        max_plantarflexion_change_deg: 0.0,
        ligaments: case
            .model
            .cables
            .iter()
            .map(|c| ReductionLigament {
                name: c.name.clone(),
                max_change_vs_parent_n: 0.0,
                max_change_vs_planar_n: 0.0,
                at_end_n: [None; 3],
            })
            .collect(),
    };
    let last = moments.len() - 1;
    for (i, p) in case.sweep.points.iter().enumerate() {
        let (pl, pa) = (&sim.sweep.points[i], &parent.sweep.points[i]);
        let Some(pose) = p.pose() else { continue };
        if !(pl.accepted && pa.accepted) {
            continue;
        }
        row.steps += 1;
        let a = anatomical_deg(&pose, left);
        row.max_abs_inversion_deg = row.max_abs_inversion_deg.max(a[1].abs());
        row.max_abs_internal_rotation_deg = row.max_abs_internal_rotation_deg.max(a[2].abs());
        row.max_abs_tz_mm = row.max_abs_tz_mm.max(pose.translation.z.abs());
        let parent_deg = crate::statics::model::paper_angle_deg(pa.q[0]);
        row.max_plantarflexion_change_deg = row.max_plantarflexion_change_deg.max((a[0] - parent_deg).abs());
        let six = case.model.state(&pose);
        let (planar_state, parent_state) = (sim.model.state(&pl.q), parent.model.state(&pa.q));
        for (k, lig) in row.ligaments.iter_mut().enumerate() {
            let Some(j) = sim.model.cables.iter().position(|c| c.name == lig.name) else { continue };
            let sagittal = six.cables[k].vector.xy().norm();
            let (fp, fa) = (planar_state.cables[j].force, parent_state.cables[j].force);
            lig.max_change_vs_parent_n = lig.max_change_vs_parent_n.max((sagittal - fa).abs());
            lig.max_change_vs_planar_n = lig.max_change_vs_planar_n.max((sagittal - fp).abs());
            if i == last {
                lig.at_end_n = [Some(sagittal), Some(fa), Some(fp)];
            }
        }
    }
    Some(row)
}

/// The summary of an experiment's spatial sweeps, beside its planar results (for the reduction).
pub fn spatial_summary(
    experiment: &Experiment,
    cases: &[SpatialCase],
    planar: &ExperimentResult,
    parents: &[ParentSweep],
) -> SpatialSummary {
    let left = experiment.atlas.is_left();
    let spec_of = |c: &SpatialCase| experiment.file.spatial.iter().find(|s| s.name == c.entry).expect("a case's entry");
    SpatialSummary {
        stamp: LAYOUT.stamp(),
        experiment: experiment.file.name.clone(),
        atlas: experiment.atlas_path.display().to_string(),
        law: experiment.file.law.name().to_string(),
        convention: CONVENTION.to_string(),
        cases: cases.iter().map(|c| summarize(c, spec_of(c), left)).collect(),
        sectioning: experiment.file.spatial.iter().flat_map(|s| sectioning(cases, s, left)).collect(),
        reduction: cases.iter().filter_map(|c| reduction(c, spec_of(c), planar, parents, left)).collect(),
    }
}

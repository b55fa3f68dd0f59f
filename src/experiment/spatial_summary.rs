//! What the spatial sweeps show (spatial/summary.json), read through their views as the planar
//! summaries are: per sweep its ranges, failures and ligament loads; per sectioning sequence
//! the laxity and load share after each cut; and the planar reduction measured under rotation:
//! how far the free sagittal sweep leaves the plane, and how its ligament forces differ from
//! the planar model's and the 3D-cable parent's.

use serde::{Deserialize, Serialize};

use super::load::{Axis, LoadKind, Response};
use super::reduction::ParentSweep;
use super::spatial::{cut_label, Dof, SpatialCase, LAYOUT};
use super::summary::{failed_steps, AcceptedSteps, FailedStep, LigamentSummary};
use super::view::{Quantity, SweepView};
use super::{Experiment, ExperimentResult};
use crate::io::stamp::Stamp;
use crate::spatial::pose::{anatomical_deg, CONVENTION};
use crate::statics::sweep::Control;

/// One ligament over one spatial sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpatialLigamentSummary {
    /// Its peaks and mean |strain| over the accepted steps (`peak_force_at_nm` is the value of
    /// the sweep where the force peaks, in the sweep's unit; the sides are its negative and
    /// positive values), as the planar summary reads them.
    #[serde(flatten)]
    pub peaks: LigamentSummary,
    /// Force at the last value \[N\] (None if that step failed).
    pub force_at_end_n: Option<f64>,
    /// Its share of the summed ligament force at the last value (None if none pulls).
    pub share_at_end: Option<f64>,
    /// Strain at the first value.
    pub strain_at_start: Option<f64>,
    /// Strain at the last value.
    pub strain_at_end: Option<f64>,
}

/// One spatial sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpatialCaseSummary {
    /// Its file stem (spatial/NAME.csv).
    pub name: String,
    /// The `[[spatial]]` entry it expands.
    pub entry: String,
    /// The load swept: a named axis, or the kind and its direction.
    pub load: String,
    /// `moment` or `force`.
    pub kind: LoadKind,
    /// The unit of the sweep's values (N*m or N).
    pub unit: String,
    /// The load's unit direction in the tibial frame.
    pub direction: [f64; 3],
    /// What the sweep moves, as its column in spatial/NAME.csv (`inversion_deg`, `tx_mm`…).
    pub response: String,
    /// The prescribed plantarflexion \[deg\], if any.
    pub plantarflexion_deg: Option<f64>,
    /// Axial compression \[N\].
    pub axial_n: f64,
    /// Where the forces act, in the TCS frame \[mm\].
    pub point_mm: [f64; 3],
    /// The ligaments cut.
    pub cut: Vec<String>,
    /// Free coordinates.
    pub dof: Dof,
    /// Values prescribed.
    pub steps: usize,
    /// The first value (in `unit`).
    pub from: f64,
    /// The last value.
    pub to: f64,
    /// The anatomical angles (plantarflexion, inversion, internal rotation) \[deg\] at the
    /// first value (None if it failed).
    pub angles_at_start_deg: Option<[f64; 3]>,
    /// The same at the last value.
    pub angles_at_end_deg: Option<[f64; 3]>,
    /// The TCS origin's translation \[mm\] at the last value.
    pub translation_at_end_mm: Option<[f64; 3]>,
    /// Steps not accepted.
    pub failed: Vec<FailedStep>,
    /// Accepted steps whose equilibrium is unstable (beyond the relative tolerance of
    /// [`crate::equilibrium::UNSTABLE_REL_TOL`]).
    pub unstable_steps: usize,
    /// Per ligament that is not cut.
    pub ligaments: Vec<SpatialLigamentSummary>,
}

/// One step of a sectioning sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SectioningStep {
    /// The cut set (`intact`, `ATF`, `ATF+CF`…).
    pub cut: String,
    /// What the sweep moves (its `response`) at the last value \[deg or mm\] (None if it failed).
    pub at_end: Option<f64>,
    /// Its change from the sequence's first set.
    pub change: Option<f64>,
    /// The remaining ligaments' shares of their summed force at the last moment.
    pub shares: Vec<(String, f64)>,
}

/// A sectioning sequence at one prescribed angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Sectioning {
    /// The `[[spatial]]` entry.
    pub entry: String,
    /// The load swept.
    pub load: String,
    /// What the sweep moves, as its column (`inversion_deg`, `tx_mm`…).
    pub response: String,
    /// The prescribed plantarflexion \[deg\], if any.
    pub plantarflexion_deg: Option<f64>,
    /// The last value, where laxity is read (in `unit`).
    pub at: f64,
    /// The unit of the sweep's values.
    pub unit: String,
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

/// The column of spatial/NAME.csv that a response is.
pub(crate) fn response_column(r: Response) -> &'static str {
    match r {
        Response::Angle(k) => ["plantarflexion_deg", "inversion_deg", "internal_rotation_deg"][k],
        Response::Translation(k) => ["tx_mm", "ty_mm", "tz_mm"][k],
    }
}

/// The response's quantity.
fn response_quantity(r: Response) -> Quantity {
    match r {
        Response::Angle(k) => Quantity::Angle(k),
        Response::Translation(k) => Quantity::Translation(k),
    }
}

fn triple(view: &dyn SweepView, k: usize, q: fn(usize) -> Quantity) -> Option<[f64; 3]> {
    Some([view.read(k, q(0))?, view.read(k, q(1))?, view.read(k, q(2))?])
}

/// The remaining ligaments' shares of their summed force at step k.
fn shares(view: &dyn SweepView, k: usize) -> Vec<(String, f64)> {
    let names = view.ligaments();
    let forces: Vec<f64> = (0..names.len()).filter_map(|l| view.read(k, Quantity::Force(l))).collect();
    let total: f64 = forces.iter().sum();
    if forces.len() != names.len() || total <= 0.0 {
        return Vec::new();
    }
    names.iter().zip(&forces).map(|(n, f)| (n.to_string(), f / total)).collect()
}

fn summarize(case: &SpatialCase) -> SpatialCaseSummary {
    let view: &dyn SweepView = case;
    let last = view.len() - 1;
    let steps = AcceptedSteps::of(view);
    let end_shares = shares(view, last);
    let ligaments = (0..view.ligaments().len())
        .map(|l| SpatialLigamentSummary {
            peaks: steps.ligament(l).clone(),
            force_at_end_n: view.read(last, Quantity::Force(l)),
            share_at_end: end_shares.get(l).map(|s| s.1),
            strain_at_start: view.read(0, Quantity::Strain(l)),
            strain_at_end: view.read(last, Quantity::Strain(l)),
        })
        .collect();
    let load = &case.load;
    SpatialCaseSummary {
        name: case.name.clone(),
        entry: case.entry.clone(),
        load: load.direction.name(),
        kind: load.direction.kind,
        unit: load.unit().into(),
        direction: load.direction.unit.into(),
        response: response_column(load.direction.response()).into(),
        plantarflexion_deg: case.plantarflexion_deg,
        axial_n: load.axial_n,
        point_mm: load.point_mm,
        cut: case.cut.clone(),
        dof: case.dof,
        steps: view.len(),
        from: view.prescribed(0),
        to: view.prescribed(last),
        angles_at_start_deg: triple(view, 0, Quantity::Angle),
        angles_at_end_deg: triple(view, last, Quantity::Angle),
        translation_at_end_mm: triple(view, last, Quantity::Translation),
        failed: failed_steps(view),
        unstable_steps: super::view::unstable_values(view).len(),
        ligaments,
    }
}

fn sectioning(cases: &[SpatialCase], spec: &super::spatial::SpatialSpec) -> Vec<Sectioning> {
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
    angles_seen
        .into_iter()
        .filter_map(|pf| {
            let seq: Vec<&&SpatialCase> = ours.iter().filter(|c| c.plantarflexion_deg == pf).collect();
            let first = seq.first()?;
            let response = first.load.direction.response();
            let end = |c: &SpatialCase| c.read(c.sweep.points.len() - 1, response_quantity(response));
            let at_first = end(first);
            Some(Sectioning {
                entry: spec.name.clone(),
                load: first.load.direction.name(),
                response: response_column(response).into(),
                plantarflexion_deg: pf,
                at: first.prescribed(first.len() - 1),
                unit: first.load.unit().into(),
                steps: seq
                    .iter()
                    .map(|c| {
                        let a = end(c);
                        SectioningStep {
                            cut: cut_label(&c.cut),
                            at_end: a,
                            change: a.zip(at_first).map(|(a, f)| a - f),
                            shares: shares(**c, c.len() - 1),
                        }
                    })
                    .collect(),
            })
        })
        .collect()
}

/// The reduction's comparison of a free, intact, unloaded sagittal spatial sweep with a
/// planar moment simulation of the same moments on the unmodified atlas, and its parent.
fn reduction(case: &SpatialCase, planar: &ExperimentResult, parents: &[ParentSweep]) -> Option<ReductionRow> {
    let left = case.left;
    let free_sagittal = case.load.direction.axis == Some(Axis::Plantarflexion)
        && case.dof == Dof::Six
        && case.plantarflexion_deg.is_none()
        && case.load.axial_n == 0.0
        && case.cut.is_empty();
    if !free_sagittal {
        return None;
    }
    let moments: Vec<f64> = case.sweep.points.iter().map(|p| p.prescribed).collect();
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
    SpatialSummary {
        stamp: LAYOUT.stamp(),
        experiment: experiment.file.name.clone(),
        atlas: experiment.atlas_path.display().to_string(),
        law: experiment.file.law.name().to_string(),
        convention: CONVENTION.to_string(),
        cases: cases.iter().map(summarize).collect(),
        sectioning: experiment.file.spatial.iter().flat_map(|s| sectioning(cases, s)).collect(),
        reduction: cases.iter().filter_map(|c| reduction(c, planar, parents)).collect(),
    }
}

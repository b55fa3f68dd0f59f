//! How plausible a run's atlas is: each ligament's 3D neutral length and its length changes to
//! the ends of a sweep against the anatomical priors ([`Priors`]), as z-scores with the sign each
//! change takes in vivo, the contacts' peak penetration against the cartilage's thickness, and
//! the male spheres' radii against the talar dome's.

use serde::{Deserialize, Serialize};

use super::{ExperimentResult, SimulationResult};
use crate::geometry::atlas::{Atlas, LigamentSpec};
use crate::geometry::priors::{End, Priors};
use crate::model::tangent::LigamentOf;
use crate::statics::sweep::{Control, Sweep};

/// A ligament's 3D length at an end of `sweep` (its TCS end carried by that step's pose) over
/// its neutral 3D length, minus 1; None where that step was not accepted or is not on its side.
pub(crate) fn length_change(ligament: &LigamentSpec, sweep: &Sweep, plantar: bool) -> Option<f64> {
    let p = sweep.end_step(plantar)?;
    let l = LigamentOf::of(ligament);
    Some(l.length_3d_at([p.q[0], p.q[1], p.q[2]]) / l.neutral_length_3d() - 1.0)
}

/// One ligament's neutral length against its prior.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LengthCheck {
    /// The ligament.
    pub ligament: String,
    /// Its 3D neutral length \[mm\].
    pub length_mm: f64,
    /// The prior's mean \[mm\].
    pub mean_mm: f64,
    /// The prior's SD \[mm\].
    pub sd_mm: f64,
    /// (length − mean) / SD.
    pub z: f64,
    /// The prior's source.
    pub source: String,
}

/// One ligament's length change to an end of the sweep against its in-vivo prior.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ChangeCheck {
    /// The ligament.
    pub ligament: String,
    /// The end of the arc.
    pub end: End,
    /// The model's change (None where the end step was not accepted).
    pub change: Option<f64>,
    /// The prior's mean.
    pub mean: f64,
    /// The prior's SD.
    pub sd: f64,
    /// (change − mean) / SD.
    pub z: Option<f64>,
    /// Whether the change has the in-vivo sign.
    pub sign_as_in_vivo: Option<bool>,
    /// The prior's source.
    pub source: String,
}

/// A contact pair's male (talar) sphere radius against a radius of the talar dome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RadiusCheck {
    /// The contact pair.
    pub contact: String,
    /// The section of the dome.
    pub region: String,
    /// The male sphere's radius \[mm\].
    pub radius_mm: f64,
    /// The prior's mean \[mm\].
    pub mean_mm: f64,
    /// The prior's SD \[mm\].
    pub sd_mm: f64,
    /// (radius − mean) / SD.
    pub z: f64,
}

/// The contacts' peak penetration (the cartilage's compression) against its thickness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CartilageCheck {
    /// Largest penetration of any pair over the sweep's accepted steps \[mm\].
    pub peak_penetration_mm: f64,
    /// The combined talar and tibial cartilage thickness of the priors \[mm\].
    pub cartilage_mm: f64,
    /// Their ratio: above 1, the compression would exceed the cartilage.
    pub fraction: f64,
}

/// An atlas's plausibility in a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Plausibility {
    /// The priors' name.
    pub priors: String,
    /// The simulation the length changes and the penetration are read along, if any.
    pub simulation: Option<String>,
    /// Neutral lengths.
    pub lengths: Vec<LengthCheck>,
    /// Length changes.
    pub changes: Vec<ChangeCheck>,
    /// Cartilage compression.
    pub cartilage: Option<CartilageCheck>,
    /// The male spheres' radii against the talar dome's (not in `worst_abs_z`).
    #[serde(default)]
    pub radii: Vec<RadiusCheck>,
    /// Attachments across the sagittal plane from their ligament's side, within the margin the
    /// atlas check accepts ([`crate::geometry::anatomy::SIDE_MARGIN_MM`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub midline: Vec<crate::geometry::anatomy::MidlineNote>,
    /// The largest |z| over the lengths and the changes.
    pub worst_abs_z: f64,
    /// Whether every change has its in-vivo sign (None where none could be read).
    pub signs_as_in_vivo: Option<bool>,
}

/// The simulation a run's length changes are read along: the moment sweep on the unmodified
/// atlas with the widest range through neutral (sim2, ±5 N·m, in experiments/paper.toml).
pub(crate) fn arc_simulation(result: &ExperimentResult) -> Option<&SimulationResult> {
    let base = result.calibrations.iter().position(|c| c.label == "base")?;
    let span = |s: &SimulationResult| {
        let (first, last) = (s.sweep.points.first()?, s.sweep.points.last()?);
        (first.prescribed < 0.0 && last.prescribed > 0.0).then(|| first.prescribed.abs().min(last.prescribed))
    };
    result
        .simulations
        .iter()
        .filter(|s| s.calibration == base && s.sweep.control == Control::Moment)
        .filter_map(|s| span(s).map(|w| (s, w)))
        .fold(None, |best: Option<(&SimulationResult, f64)>, (s, w)| match best {
            Some((_, b)) if b >= w => best,
            _ => Some((s, w)),
        })
        .map(|(s, _)| s)
}

/// The plausibility of `atlas` (the run's unmodified atlas) against `priors`, its changes and
/// penetration along `arc_simulation`. Priors naming a ligament the atlas lacks are skipped.
pub fn plausibility(priors: &Priors, atlas: &Atlas, result: &ExperimentResult) -> Plausibility {
    let sim = arc_simulation(result);
    let lengths: Vec<LengthCheck> = priors
        .length
        .iter()
        .filter_map(|p| {
            let l = &atlas.ligaments[atlas.ligament_index(&p.ligament)?];
            let length_mm = l.neutral_length_3d();
            Some(LengthCheck {
                ligament: p.ligament.clone(),
                length_mm,
                mean_mm: p.mean_mm,
                sd_mm: p.sd_mm,
                z: (length_mm - p.mean_mm) / p.sd_mm,
                source: p.source.clone(),
            })
        })
        .collect();
    let changes: Vec<ChangeCheck> = priors
        .length_change
        .iter()
        .filter_map(|p| {
            let l = &atlas.ligaments[atlas.ligament_index(&p.ligament)?];
            let change = sim.and_then(|s| length_change(l, &s.sweep, p.end == End::Plantar));
            Some(ChangeCheck {
                ligament: p.ligament.clone(),
                end: p.end,
                change,
                mean: p.mean,
                sd: p.sd,
                z: change.map(|c| (c - p.mean) / p.sd),
                sign_as_in_vivo: change.map(|c| c * p.mean > 0.0),
                source: p.source.clone(),
            })
        })
        .collect();
    let cartilage = sim.zip(priors.cartilage_mm()).and_then(|(s, cartilage_mm)| {
        let peak = s
            .sweep
            .points
            .iter()
            .filter(|p| p.accepted)
            .flat_map(|p| s.model.state(&p.q).contacts.into_iter().map(|c| c.penetration))
            .reduce(f64::max)?;
        Some(CartilageCheck { peak_penetration_mm: peak, cartilage_mm, fraction: peak / cartilage_mm })
    });
    let radii = priors
        .radius
        .iter()
        .filter_map(|p| {
            let c = atlas.contacts.iter().find(|c| c.name == p.contact)?;
            Some(RadiusCheck {
                contact: p.contact.clone(),
                region: p.region.clone(),
                radius_mm: c.tcs_radius,
                mean_mm: p.mean_mm,
                sd_mm: p.sd_mm,
                z: (c.tcs_radius - p.mean_mm) / p.sd_mm,
            })
        })
        .collect();
    let worst_abs_z =
        lengths.iter().map(|l| l.z.abs()).chain(changes.iter().filter_map(|c| c.z.map(f64::abs))).fold(0.0, f64::max);
    let signs: Vec<bool> = changes.iter().filter_map(|c| c.sign_as_in_vivo).collect();
    let attachments: Vec<_> = atlas
        .ligaments
        .iter()
        .map(|l| crate::geometry::anatomy::Attachments { name: &l.name, tfs: l.tfs, tcs: l.tcs })
        .collect();
    let midline = crate::geometry::anatomy::near_midline(&atlas.meta.side, &attachments);
    Plausibility {
        priors: priors.meta.name.clone(),
        simulation: sim.map(|s| s.spec.name.clone()),
        lengths,
        changes,
        cartilage,
        radii,
        midline,
        worst_abs_z,
        signs_as_in_vivo: (!signs.is_empty()).then(|| signs.iter().all(|&s| s)),
    }
}

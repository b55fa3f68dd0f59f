//! Why the paper's simulation #3 (PTT's TFS attachment moved +1 mm in y, Section 3.1) cannot
//! show its reported plantarflexion findings on the bundled atlases: every reading of the
//! modification leaves PTT slack at the plantarflexion end, where the state is then simulation
//! #2's. The readings: the shift in the TFS or the TCS attachment, +1 or −1 mm, the slack length
//! recomputed (slack at the new neutral) or kept (the old one, as a reference strain), and
//! (A, B) refitted to the modified geometry or kept. The example `sim3_readings` prints them and
//! tests/integration/sim3.rs checks them; both include this file.

use talus::calibration::calibrate;
use talus::error::{Error, Result};
use talus::experiment::{Experiment, Loading};
use talus::geometry::atlas::Atlas;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::{paper_angle_deg, PlanarModel};

/// The plantarflexion end of a sweep: what the readings compare.
struct End {
    theta_deg: f64,
    /// Every ligament's force, then the contact force \[N\].
    forces: Vec<f64>,
    ptt_force_n: f64,
    ptt_shortfall_mm: f64,
}

/// One reading of simulation #3 and what it gives at the plantarflexion end of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sim3Reading {
    /// `tfs` or `tcs`: the attachment moved.
    pub attachment: &'static str,
    /// The shift along y \[mm\].
    pub shift_mm: f64,
    /// Whether the slack length is kept from the unmodified geometry (else recomputed).
    pub slack_kept: bool,
    /// Whether (A, B) are refitted to the modified geometry (else kept from simulation #2).
    pub refitted: bool,
    /// PTT's force at the plantarflexion end \[N\].
    pub ptt_force_n: f64,
    /// How much shorter PTT's planar slack length would have to be to engage there \[mm\]
    /// (its slack length minus its length; negative when it is taut).
    pub ptt_shortfall_mm: f64,
    /// θ at the plantarflexion end minus simulation #2's \[deg\].
    pub delta_theta_deg: f64,
    /// Largest difference from simulation #2 there of any ligament's or the contact's force \[N\].
    pub delta_force_n: f64,
}

/// Every reading of simulation #3 on `atlas`, under the loads of the experiment's simulation
/// `reference` (the paper's #2, −5 to 5 N·m), against that simulation on the same atlas.
pub fn sim3_readings(experiment: &Experiment, atlas: &Atlas, reference: &str) -> Result<Vec<Sim3Reading>> {
    let sim = experiment.file.simulations.iter().find(|s| s.name == reference).ok_or_else(|| {
        Error::invalid(&experiment.path, "experiment", "simulation", reference.into(), "no simulation of that name")
    })?;
    let loading = sim.loading(&experiment.path, &format!("simulation {reference:?}"), atlas)?;
    let settings = experiment.calibration_settings();
    let law = settings.law;
    let params =
        |a: &Atlas| -> Result<Vec<[f64; 2]>> { Ok(calibrate(a, &settings)?.fits.iter().map(|f| [f.a, f.b]).collect()) };
    let ptt = atlas.ligament_index("PTT").ok_or_else(|| {
        Error::invalid(
            &experiment.path,
            "atlas",
            "ligament",
            "PTT".into(),
            "simulation #3 moves PTT: the atlas has none",
        )
    })?;
    let base_params = params(atlas)?;
    let solver = EquilibriumSolver::new();
    let end = |model: &PlanarModel, loading: &Loading| -> Result<End> {
        let sweep = loading.run(model, &solver)?;
        let last = sweep.points.last().filter(|p| p.accepted).ok_or_else(|| {
            Error::solver("simulation #3 readings", "the plantarflexion end of the sweep is not accepted")
        })?;
        let state = model.state(&last.q);
        let mut forces: Vec<f64> = state.cables.iter().map(|c| c.force).collect();
        forces.push(state.contact_force());
        Ok(End {
            theta_deg: paper_angle_deg(last.q[0]),
            forces,
            ptt_force_n: state.cables[ptt].force,
            ptt_shortfall_mm: model.cables[ptt].slack_length - state.cables[ptt].length,
        })
    };
    let sim2 = end(&PlanarModel::new(atlas, law, &base_params)?, &loading)?;
    let mut readings = Vec::new();
    for attachment in ["tfs", "tcs"] {
        for shift_mm in [1.0, -1.0] {
            for slack_kept in [false, true] {
                for refitted in [true, false] {
                    let mut modified = atlas.clone();
                    let l = &mut modified.ligaments[ptt];
                    let before = l.slack_length_2d();
                    match attachment {
                        "tfs" => l.tfs[1] += shift_mm,
                        _ => l.tcs[1] += shift_mm,
                    }
                    if slack_kept {
                        // The old planar slack length: the new neutral length strained from it.
                        l.reference_strain = (1.0 + l.reference_strain) * l.slack_length_2d() / before - 1.0;
                    }
                    modified.validate(&experiment.path)?;
                    let p = if refitted { params(&modified)? } else { base_params.clone() };
                    let e = end(&PlanarModel::new(&modified, law, &p)?, &loading)?;
                    readings.push(Sim3Reading {
                        attachment,
                        shift_mm,
                        slack_kept,
                        refitted,
                        ptt_force_n: e.ptt_force_n,
                        ptt_shortfall_mm: e.ptt_shortfall_mm,
                        delta_theta_deg: e.theta_deg - sim2.theta_deg,
                        delta_force_n: e
                            .forces
                            .iter()
                            .zip(&sim2.forces)
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max),
                    });
                }
            }
        }
    }
    Ok(readings)
}

//! Named outputs of a pipeline run, read off the experiment's summaries, fits and atlas:
//! `SIM.dorsiflexion_deg`, `SIM.plantarflexion_deg`, `SIM.total_range_deg`,
//! `SIM.peak_contact_force_n`, `SIM.peak_contact_force_dorsi_n`, `SIM.peak_contact_force_plantar_n`,
//! `SIM.peak_force_n.LIG`, `SIM.peak_ligament_force_n` (the largest over the ligaments),
//! `SIM.peak_force_dorsi_n.LIG`, `SIM.peak_force_plantar_n.LIG`,
//! `SIM.peak_strain.LIG`, `SIM.mean_abs_strain.LIG`, `SIM.mean_peak_force_3d_n`,
//! `fit.LIG.A`, `fit.LIG.B` (the base calibration), `frontal_angle.LIG` (the angle of the
//! ligament's frontal-plane projection to the z-axis \[deg\]), `length_3d.LIG` (its 3D length at
//! neutral \[mm\]), `SIM.length_change_dorsi.LIG` and `SIM.length_change_plantar.LIG` (its 3D
//! length at the sweep's dorsiflexion or plantarflexion end over its neutral one, minus 1: de Asla
//! et al. 2009's in-vivo measure), and values at a point of a sweep,
//! interpolated between the two accepted steps around it: `SIM.theta_deg_at.M`,
//! `SIM.force_n_at.M.LIG`, `SIM.strain_at.M.LIG`, `SIM.contact_force_n_at.M` (at the moment
//! M [N·m]) and `SIM.moment_nm_at.DEG` (the moment at the angle DEG, the paper's sense).

use std::fmt;
use std::str::FromStr;

use std::cell::OnceCell;

use super::plausibility::length_change;
use super::summary::{ranges, AcceptedSteps, SimulationSummary};
use super::ExperimentResult;
use crate::calibration::ligament::FitReport;
use crate::geometry::atlas::Atlas;
use crate::model::span::PlacementOf;
use crate::statics::model::paper_angle_deg;
use crate::statics::sweep::{Control, SweepPoint};

/// What an output is read from: a run, its base fits and its atlas. The peaks and means of a
/// simulation are read off its accepted steps, placed once per simulation and only for the
/// elements an output names (a study's sample builds no table and no summary).
pub struct Context<'a> {
    /// The base calibration's fits (of the unmodified atlas; none if no simulation uses it).
    fits: &'a [FitReport],
    /// The atlas the run used.
    atlas: &'a Atlas,
    /// The run's results.
    result: &'a ExperimentResult,
    /// Per simulation, its accepted steps once an output has asked for them, when every step
    /// was accepted (a peak or mean over the accepted ones only would be biased).
    whole: Vec<OnceCell<Option<AcceptedSteps<'a>>>>,
}

impl<'a> Context<'a> {
    /// The context of a run on `atlas`, its fits those of its base calibration.
    pub fn new(result: &'a ExperimentResult, atlas: &'a Atlas) -> Context<'a> {
        Context {
            fits: result.base().map_or(&[], |c| &c.calibration.fits),
            atlas,
            result,
            whole: result.simulations.iter().map(|_| OnceCell::new()).collect(),
        }
    }

    /// The accepted steps of simulation `k`, if every one of its steps was accepted.
    fn whole_sweep(&self, k: usize) -> Option<&AcceptedSteps<'a>> {
        let sim = &self.result.simulations[k];
        self.whole[k]
            .get_or_init(|| sim.sweep.points.iter().all(|p| p.accepted).then(|| AcceptedSteps::of(sim)))
            .as_ref()
    }
}

/// What an output reads at a point of a sweep: at a moment M [N·m], the angle, a ligament's
/// force or strain, the contact force; at an angle \[deg\], the moment.
#[derive(Clone, Debug, PartialEq)]
pub enum AtQuantity {
    /// `theta_deg_at.M` \[deg\].
    Theta,
    /// `force_n_at.M.LIG` \[N\].
    Force(String),
    /// `strain_at.M.LIG` (a fraction).
    Strain(String),
    /// `contact_force_n_at.M`: of both pairs \[N\].
    Contact,
    /// `moment_nm_at.DEG` \[N·m\].
    Moment,
}

/// A number read off a sweep point (the coordinate of an `…_at.X` output, or its value).
type Reading<'a> = Box<dyn Fn(&SweepPoint) -> f64 + 'a>;

/// One output of interest.
#[derive(Clone, Debug, PartialEq)]
pub enum Output {
    /// `SIM.dorsiflexion_deg`: range at the most negative load \[deg\].
    Dorsiflexion(String),
    /// `SIM.plantarflexion_deg`: range at the most positive load \[deg\].
    Plantarflexion(String),
    /// `SIM.total_range_deg`: their sum \[deg\].
    TotalRange(String),
    /// `SIM.peak_contact_force_n` \[N\].
    PeakContact(String),
    /// `SIM.peak_contact_force_dorsi_n`: over the dorsiflexion loads \[N\].
    PeakContactDorsi(String),
    /// `SIM.peak_contact_force_plantar_n`: over the plantarflexion loads \[N\].
    PeakContactPlantar(String),
    /// `SIM.peak_force_n.LIG` \[N\].
    PeakForce(String, String),
    /// `SIM.peak_ligament_force_n`: the largest peak over the ligaments \[N\].
    PeakLigamentForce(String),
    /// `SIM.peak_force_dorsi_n.LIG`: over the dorsiflexion loads \[N\].
    PeakForceDorsi(String, String),
    /// `SIM.peak_force_plantar_n.LIG`: over the plantarflexion loads \[N\].
    PeakForcePlantar(String, String),
    /// `SIM.mean_peak_force_3d_n`: of the simulation's calibration \[N\].
    MeanPeak3d(String),
    /// `frontal_angle.LIG`: of the frontal-plane projection to the z-axis \[deg\].
    FrontalAngle(String),
    /// `length_3d.LIG`: the ligament's 3D length at neutral \[mm\] (an anatomist's check).
    Length3d(String),
    /// A value at a point of the sweep (`SIM.theta_deg_at.M`, …), interpolated.
    At(String, AtQuantity, f64),
    /// `SIM.length_change_dorsi.LIG`: 3D length at the dorsiflexion end over neutral, − 1.
    LengthChangeDorsi(String, String),
    /// `SIM.length_change_plantar.LIG`: 3D length at the plantarflexion end over neutral, − 1.
    LengthChangePlantar(String, String),
    /// `SIM.peak_strain.LIG` (a fraction).
    PeakStrain(String, String),
    /// `SIM.mean_abs_strain.LIG`: mean of |ε| over the steps (a fraction).
    MeanAbsStrain(String, String),
    /// `fit.LIG.A` of the base calibration \[N\].
    FitA(String),
    /// `fit.LIG.B` of the base calibration.
    FitB(String),
}

impl FromStr for Output {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split('.').collect();
        let o = |sim: &str| sim.to_string();
        Ok(match parts.as_slice() {
            ["fit", lig, "A"] => Output::FitA(o(lig)),
            ["fit", lig, "B"] => Output::FitB(o(lig)),
            ["frontal_angle", lig] => Output::FrontalAngle(o(lig)),
            ["length_3d", lig] => Output::Length3d(o(lig)),
            [sim, kind @ ("theta_deg_at" | "contact_force_n_at" | "moment_nm_at"), at @ ..] if !at.is_empty() => {
                let quantity = match *kind {
                    "theta_deg_at" => AtQuantity::Theta,
                    "contact_force_n_at" => AtQuantity::Contact,
                    _ => AtQuantity::Moment,
                };
                Output::At(o(sim), quantity, number(s, at)?)
            }
            [sim, kind @ ("force_n_at" | "strain_at"), at @ .., lig] if !at.is_empty() => {
                let quantity =
                    if *kind == "force_n_at" { AtQuantity::Force(o(lig)) } else { AtQuantity::Strain(o(lig)) };
                Output::At(o(sim), quantity, number(s, at)?)
            }
            [sim, "peak_contact_force_dorsi_n"] => Output::PeakContactDorsi(o(sim)),
            [sim, "peak_contact_force_plantar_n"] => Output::PeakContactPlantar(o(sim)),
            [sim, "peak_force_dorsi_n", lig] => Output::PeakForceDorsi(o(sim), o(lig)),
            [sim, "peak_force_plantar_n", lig] => Output::PeakForcePlantar(o(sim), o(lig)),
            [sim, "mean_peak_force_3d_n"] => Output::MeanPeak3d(o(sim)),
            [sim, "dorsiflexion_deg"] => Output::Dorsiflexion(o(sim)),
            [sim, "plantarflexion_deg"] => Output::Plantarflexion(o(sim)),
            [sim, "total_range_deg"] => Output::TotalRange(o(sim)),
            [sim, "peak_contact_force_n"] => Output::PeakContact(o(sim)),
            [sim, "peak_force_n", lig] => Output::PeakForce(o(sim), o(lig)),
            [sim, "peak_ligament_force_n"] => Output::PeakLigamentForce(o(sim)),
            [sim, "peak_strain", lig] => Output::PeakStrain(o(sim), o(lig)),
            [sim, "length_change_dorsi", lig] => Output::LengthChangeDorsi(o(sim), o(lig)),
            [sim, "length_change_plantar", lig] => Output::LengthChangePlantar(o(sim), o(lig)),
            [sim, "mean_abs_strain", lig] => Output::MeanAbsStrain(o(sim), o(lig)),
            _ => {
                return Err(format!(
                    "`{s}` is not an output: use SIM.dorsiflexion_deg, SIM.plantarflexion_deg, SIM.total_range_deg, \
                     SIM.peak_contact_force_n, SIM.peak_contact_force_dorsi_n, SIM.peak_contact_force_plantar_n, \
                     SIM.peak_force_n.LIG, SIM.peak_ligament_force_n, SIM.peak_force_dorsi_n.LIG, SIM.peak_force_plantar_n.LIG, SIM.peak_strain.LIG, \
                     SIM.mean_abs_strain.LIG, SIM.length_change_dorsi.LIG, SIM.length_change_plantar.LIG, \
                     SIM.mean_peak_force_3d_n, SIM.theta_deg_at.M, SIM.force_n_at.M.LIG, \
                     SIM.strain_at.M.LIG, SIM.contact_force_n_at.M, SIM.moment_nm_at.DEG, fit.LIG.A, fit.LIG.B, \
                     frontal_angle.LIG or length_3d.LIG"
                ))
            }
        })
    }
}

/// The number of an `…_at.X` output, whose dots split it into parts.
fn number(output: &str, parts: &[&str]) -> Result<f64, String> {
    let text = parts.join(".");
    text.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{output}`: `{text}` is not a finite number"))
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Output::Dorsiflexion(s) => write!(f, "{s}.dorsiflexion_deg"),
            Output::Plantarflexion(s) => write!(f, "{s}.plantarflexion_deg"),
            Output::TotalRange(s) => write!(f, "{s}.total_range_deg"),
            Output::PeakContact(s) => write!(f, "{s}.peak_contact_force_n"),
            Output::PeakContactDorsi(s) => write!(f, "{s}.peak_contact_force_dorsi_n"),
            Output::PeakContactPlantar(s) => write!(f, "{s}.peak_contact_force_plantar_n"),
            Output::PeakForce(s, l) => write!(f, "{s}.peak_force_n.{l}"),
            Output::PeakLigamentForce(s) => write!(f, "{s}.peak_ligament_force_n"),
            Output::PeakForceDorsi(s, l) => write!(f, "{s}.peak_force_dorsi_n.{l}"),
            Output::PeakForcePlantar(s, l) => write!(f, "{s}.peak_force_plantar_n.{l}"),
            Output::MeanPeak3d(s) => write!(f, "{s}.mean_peak_force_3d_n"),
            Output::FrontalAngle(l) => write!(f, "frontal_angle.{l}"),
            Output::Length3d(l) => write!(f, "length_3d.{l}"),
            Output::At(s, q, x) => match q {
                AtQuantity::Theta => write!(f, "{s}.theta_deg_at.{x}"),
                AtQuantity::Force(l) => write!(f, "{s}.force_n_at.{x}.{l}"),
                AtQuantity::Strain(l) => write!(f, "{s}.strain_at.{x}.{l}"),
                AtQuantity::Contact => write!(f, "{s}.contact_force_n_at.{x}"),
                AtQuantity::Moment => write!(f, "{s}.moment_nm_at.{x}"),
            },
            Output::PeakStrain(s, l) => write!(f, "{s}.peak_strain.{l}"),
            Output::LengthChangeDorsi(s, l) => write!(f, "{s}.length_change_dorsi.{l}"),
            Output::LengthChangePlantar(s, l) => write!(f, "{s}.length_change_plantar.{l}"),
            Output::MeanAbsStrain(s, l) => write!(f, "{s}.mean_abs_strain.{l}"),
            Output::FitA(l) => write!(f, "fit.{l}.A"),
            Output::FitB(l) => write!(f, "fit.{l}.B"),
        }
    }
}

impl Output {
    /// The simulation an output reads, if any.
    pub fn simulation(&self) -> Option<&str> {
        match self {
            Output::FitA(_) | Output::FitB(_) | Output::FrontalAngle(_) | Output::Length3d(_) => None,
            Output::Dorsiflexion(s)
            | Output::Plantarflexion(s)
            | Output::TotalRange(s)
            | Output::PeakContact(s)
            | Output::PeakContactDorsi(s)
            | Output::PeakContactPlantar(s)
            | Output::PeakForce(s, _)
            | Output::PeakLigamentForce(s)
            | Output::PeakForceDorsi(s, _)
            | Output::PeakForcePlantar(s, _)
            | Output::MeanPeak3d(s)
            | Output::At(s, ..)
            | Output::PeakStrain(s, _)
            | Output::LengthChangeDorsi(s, _)
            | Output::LengthChangePlantar(s, _)
            | Output::MeanAbsStrain(s, _) => Some(s),
        }
    }

    /// The ligament an output reads, if any.
    pub fn ligament(&self) -> Option<&str> {
        match self {
            Output::PeakForce(_, l)
            | Output::PeakForceDorsi(_, l)
            | Output::PeakForcePlantar(_, l)
            | Output::FrontalAngle(l)
            | Output::Length3d(l)
            | Output::PeakStrain(_, l)
            | Output::LengthChangeDorsi(_, l)
            | Output::LengthChangePlantar(_, l)
            | Output::MeanAbsStrain(_, l)
            | Output::FitA(l)
            | Output::FitB(l)
            | Output::At(_, AtQuantity::Force(l) | AtQuantity::Strain(l), _) => Some(l),
            _ => None,
        }
    }

    /// Whether the experiment has what this output names: its simulation, its ligament, and
    /// the point of an `…_at.X` output within the sweep's prescribed range.
    pub fn check(&self, experiment: &super::Experiment) -> Result<(), String> {
        if let Some(sim) = self.simulation() {
            let Some(spec) = experiment.file.simulations.iter().find(|s| s.name == sim) else {
                return Err(format!("the experiment has no simulation `{sim}`"));
            };
            if let Output::At(_, q, x) = self {
                // A moment under moment control, an angle under angle control, is prescribed:
                // its point must lie in the range (the other, a reaction, is known only after).
                let (range, unit) = match (spec.control, q) {
                    (Control::Moment, AtQuantity::Moment) | (Control::Angle, AtQuantity::Theta) => (None, ""),
                    (Control::Moment, _) => (spec.from_nm.zip(spec.to_nm), "N·m"),
                    (Control::Angle, AtQuantity::Moment) => (spec.from_deg.zip(spec.to_deg), "deg"),
                    (Control::Angle, _) => (None, ""),
                };
                if let Some((a, b)) = range {
                    if !(a.min(b) <= *x && *x <= a.max(b)) {
                        return Err(format!("{x} is outside the range of `{sim}`, {a} to {b} {unit}"));
                    }
                }
            }
        }
        if matches!(self, Output::FitA(_) | Output::FitB(_))
            && experiment.file.simulations.iter().all(|s| !s.modify.is_empty())
        {
            return Err("every simulation modifies the atlas: there is no base calibration to read the fit from".into());
        }
        if let Some(l) = self.ligament() {
            if experiment.atlas.ligament_index(l).is_none() {
                return Err(format!("the atlas has no ligament `{l}`"));
            }
        }
        Ok(())
    }

    /// The value in a run's results; None where it does not exist or depends on a load step
    /// that was not accepted: a range needs its end step, `theta_deg_at` the two steps around
    /// its load, and a peak or mean over the sweep every step (over the accepted ones only it
    /// would be biased). Outputs of the calibration and the atlas never depend on the statics.
    pub fn value(&self, c: &Context) -> Option<f64> {
        let run = |name: &str| c.result.simulations.iter().find(|r| r.spec.name == name);
        let fit = |l: &str| c.fits.iter().find(|f| f.name == l);
        match self {
            Output::FitA(l) => Some(fit(l)?.a),
            Output::FitB(l) => Some(fit(l)?.b),
            Output::FrontalAngle(l) => {
                let spec = c.atlas.ligaments.iter().find(|x| &x.name == l)?;
                let (dy, dz) = (spec.tcs[1] - spec.tfs[1], spec.tcs[2] - spec.tfs[2]);
                Some(dy.abs().atan2(dz.abs()).to_degrees())
            }
            Output::Length3d(l) => Some(c.atlas.ligaments.iter().find(|x| &x.name == l)?.neutral_length_3d()),
            Output::At(s, q, x) => {
                let run = run(s)?;
                let control = run.sweep.control;
                let angle =
                    |p: &SweepPoint| if control == Control::Angle { p.prescribed } else { paper_angle_deg(p.q[0]) };
                let cable = |l: &str| run.model.cables.iter().find(|c| c.name == l);
                // Only the element read is placed: the whole model's state is not needed.
                let at = |p: &SweepPoint| PlacementOf::new([p.q[0], p.q[1], p.q[2]]);
                let (key, value): (Reading, Reading) = match q {
                    AtQuantity::Theta => (Box::new(|p| p.m_ext_nm), Box::new(angle)),
                    AtQuantity::Moment => (Box::new(angle), Box::new(|p| p.m_ext_nm)),
                    AtQuantity::Contact => {
                        (Box::new(|p| p.m_ext_nm), Box::new(move |p| run.model.contact_force(&at(p))))
                    }
                    AtQuantity::Force(l) => {
                        let c = cable(l)?;
                        (Box::new(|p| p.m_ext_nm), Box::new(move |p| c.state(&at(p)).force))
                    }
                    AtQuantity::Strain(l) => {
                        let c = cable(l)?;
                        (Box::new(|p| p.m_ext_nm), Box::new(move |p| c.state(&at(p)).strain))
                    }
                };
                // Between the two steps around x, both accepted (never across a failed one).
                let w = run.sweep.points.windows(2).find(|w| {
                    let (k0, k1) = (key(&w[0]), key(&w[1]));
                    k0.min(k1) <= *x && *x <= k0.max(k1)
                })?;
                if !(w[0].accepted && w[1].accepted) {
                    return None;
                }
                let (k0, v0, k1, v1) = (key(&w[0]), value(&w[0]), key(&w[1]), value(&w[1]));
                Some(if k1 == k0 { v0 } else { v0 + (v1 - v0) * (x - k0) / (k1 - k0) })
            }
            _ => self.of_run(c),
        }
    }

    /// The value of an output [`Output::from_summaries`] reads, computed from the run itself,
    /// with the same rule (a peak or mean needs every step accepted).
    fn of_run(&self, c: &Context) -> Option<f64> {
        let k = c.result.simulations.iter().position(|r| Some(r.spec.name.as_str()) == self.simulation())?;
        let sim = &c.result.simulations[k];
        let lig = |l: &str| sim.model.cables.iter().position(|x| x.name == l);
        let whole = || c.whole_sweep(k);
        match self {
            Output::Dorsiflexion(_) => ranges(&sim.sweep).0,
            Output::Plantarflexion(_) => ranges(&sim.sweep).1,
            Output::TotalRange(_) => {
                let (d, p) = ranges(&sim.sweep);
                d.zip(p).map(|(d, p)| d + p)
            }
            Output::PeakContact(_) => Some(whole()?.contact().peak_n),
            Output::PeakContactDorsi(_) => Some(whole()?.contact().dorsi_n),
            Output::PeakContactPlantar(_) => Some(whole()?.contact().plantar_n),
            Output::PeakForce(_, l) => Some(whole()?.ligament(lig(l)?).peak_force_n),
            Output::PeakLigamentForce(_) => {
                let steps = whole()?;
                (0..sim.model.cables.len()).map(|i| steps.ligament(i).peak_force_n).reduce(f64::max)
            }
            Output::PeakForceDorsi(_, l) => Some(whole()?.ligament(lig(l)?).peak_force_dorsi_n),
            Output::PeakForcePlantar(_, l) => Some(whole()?.ligament(lig(l)?).peak_force_plantar_n),
            Output::PeakStrain(_, l) => Some(whole()?.ligament(lig(l)?).peak_strain),
            Output::MeanAbsStrain(_, l) => Some(whole()?.ligament(lig(l)?).mean_abs_strain),
            Output::LengthChangeDorsi(_, l) | Output::LengthChangePlantar(_, l) => {
                let atlas = c.result.calibrations[sim.calibration].fitted.atlas();
                let plantar = matches!(self, Output::LengthChangePlantar(..));
                length_change(&atlas.ligaments[atlas.ligament_index(l)?], &sim.sweep, plantar)
            }
            Output::MeanPeak3d(_) => {
                Some(c.result.calibrations[sim.calibration].calibration.targets.mean_peak_force_3d())
            }
            Output::FitA(_) | Output::FitB(_) | Output::FrontalAngle(_) | Output::Length3d(_) | Output::At(..) => None,
        }
    }

    /// The value read off simulation summaries alone (summary.json): ranges, peaks and means,
    /// with the dependency rule of [`Output::value`] (a peak or mean needs every step
    /// accepted). None for outputs of the calibration, the atlas or a sweep's rows.
    pub fn from_summaries(&self, simulations: &[SimulationSummary]) -> Option<f64> {
        let sim = |name: &str| simulations.iter().find(|s| s.name == name);
        let whole_sweep = |name: &str| sim(name).filter(|s| s.accepted_steps == s.steps);
        let lig = |s: &SimulationSummary, l: &str| s.ligaments.iter().find(|x| x.name == l).cloned();
        match self {
            Output::Dorsiflexion(s) => sim(s)?.dorsiflexion_deg,
            Output::Plantarflexion(s) => sim(s)?.plantarflexion_deg,
            Output::TotalRange(s) => sim(s)?.total_range_deg,
            Output::PeakContact(s) => Some(whole_sweep(s)?.peak_contact_force_n),
            Output::PeakContactDorsi(s) => Some(whole_sweep(s)?.peak_contact_force_dorsi_n),
            Output::PeakContactPlantar(s) => Some(whole_sweep(s)?.peak_contact_force_plantar_n),
            Output::PeakForce(s, l) => Some(lig(whole_sweep(s)?, l)?.peak_force_n),
            Output::PeakLigamentForce(s) => whole_sweep(s)?.ligaments.iter().map(|l| l.peak_force_n).reduce(f64::max),
            Output::PeakForceDorsi(s, l) => Some(lig(whole_sweep(s)?, l)?.peak_force_dorsi_n),
            Output::PeakForcePlantar(s, l) => Some(lig(whole_sweep(s)?, l)?.peak_force_plantar_n),
            Output::PeakStrain(s, l) => Some(lig(whole_sweep(s)?, l)?.peak_strain),
            Output::MeanAbsStrain(s, l) => Some(lig(whole_sweep(s)?, l)?.mean_abs_strain),
            Output::MeanPeak3d(s) => Some(sim(s)?.mean_peak_force_3d_n),
            Output::FitA(_)
            | Output::FitB(_)
            | Output::FrontalAngle(_)
            | Output::Length3d(_)
            | Output::LengthChangeDorsi(..)
            | Output::LengthChangePlantar(..)
            | Output::At(..) => None,
        }
    }
}

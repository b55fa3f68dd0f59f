//! Named outputs of a study sample, read off the experiment's summaries and fits:
//! `SIM.dorsiflexion_deg`, `SIM.plantarflexion_deg`, `SIM.total_range_deg`,
//! `SIM.peak_contact_force_n`, `SIM.peak_force_n.LIG`, `SIM.peak_strain.LIG`,
//! `SIM.mean_abs_strain.LIG`, and `fit.LIG.A`, `fit.LIG.B` (the base calibration).

use std::fmt;
use std::str::FromStr;

use crate::calibration::fit::FitReport;
use crate::export::summary::SimulationSummary;

/// One output of interest.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    Dorsiflexion(String),
    Plantarflexion(String),
    TotalRange(String),
    PeakContact(String),
    PeakForce(String, String),
    PeakStrain(String, String),
    MeanAbsStrain(String, String),
    FitA(String),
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
            [sim, "dorsiflexion_deg"] => Output::Dorsiflexion(o(sim)),
            [sim, "plantarflexion_deg"] => Output::Plantarflexion(o(sim)),
            [sim, "total_range_deg"] => Output::TotalRange(o(sim)),
            [sim, "peak_contact_force_n"] => Output::PeakContact(o(sim)),
            [sim, "peak_force_n", lig] => Output::PeakForce(o(sim), o(lig)),
            [sim, "peak_strain", lig] => Output::PeakStrain(o(sim), o(lig)),
            [sim, "mean_abs_strain", lig] => Output::MeanAbsStrain(o(sim), o(lig)),
            _ => {
                return Err(format!(
                    "`{s}` is not an output: use SIM.dorsiflexion_deg, SIM.plantarflexion_deg, SIM.total_range_deg, \
                     SIM.peak_contact_force_n, SIM.peak_force_n.LIG, SIM.peak_strain.LIG, SIM.mean_abs_strain.LIG, \
                     fit.LIG.A or fit.LIG.B"
                ))
            }
        })
    }
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Output::Dorsiflexion(s) => write!(f, "{s}.dorsiflexion_deg"),
            Output::Plantarflexion(s) => write!(f, "{s}.plantarflexion_deg"),
            Output::TotalRange(s) => write!(f, "{s}.total_range_deg"),
            Output::PeakContact(s) => write!(f, "{s}.peak_contact_force_n"),
            Output::PeakForce(s, l) => write!(f, "{s}.peak_force_n.{l}"),
            Output::PeakStrain(s, l) => write!(f, "{s}.peak_strain.{l}"),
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
            Output::FitA(_) | Output::FitB(_) => None,
            Output::Dorsiflexion(s)
            | Output::Plantarflexion(s)
            | Output::TotalRange(s)
            | Output::PeakContact(s)
            | Output::PeakForce(s, _)
            | Output::PeakStrain(s, _)
            | Output::MeanAbsStrain(s, _) => Some(s),
        }
    }

    /// The ligament an output reads, if any.
    pub fn ligament(&self) -> Option<&str> {
        match self {
            Output::PeakForce(_, l)
            | Output::PeakStrain(_, l)
            | Output::MeanAbsStrain(_, l)
            | Output::FitA(l)
            | Output::FitB(l) => Some(l),
            _ => None,
        }
    }

    /// The value in a sample's results; None where it does not exist.
    pub fn value(&self, sims: &[SimulationSummary], fits: &[FitReport]) -> Option<f64> {
        let sim = |name: &str| sims.iter().find(|s| s.name == name);
        let lig = |s: &SimulationSummary, l: &str| s.ligaments.iter().find(|x| x.name == l).cloned();
        let fit = |l: &str| fits.iter().find(|f| f.name == l);
        match self {
            Output::Dorsiflexion(s) => sim(s)?.dorsiflexion_deg,
            Output::Plantarflexion(s) => sim(s)?.plantarflexion_deg,
            Output::TotalRange(s) => sim(s)?.total_range_deg,
            Output::PeakContact(s) => Some(sim(s)?.peak_contact_force_n),
            Output::PeakForce(s, l) => Some(lig(sim(s)?, l)?.peak_force_n),
            Output::PeakStrain(s, l) => Some(lig(sim(s)?, l)?.peak_strain),
            Output::MeanAbsStrain(s, l) => Some(lig(sim(s)?, l)?.mean_abs_strain),
            Output::FitA(l) => Some(fit(l)?.a),
            Output::FitB(l) => Some(fit(l)?.b),
        }
    }
}

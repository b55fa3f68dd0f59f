//! Calibration (Section 2.3): 3D targets, then one planar (A, B) fit per ligament (Eq. 10).

pub mod fit;
pub mod fitted;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::geometry::atlas::Atlas;
use crate::model::law::Law;
use crate::targets::{Targets, PAPER_DISPLACEMENTS_MM};
use fit::{fit_ligament, FitReport, FitSettings};

/// What a calibration needs besides the atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSettings {
    pub law: Law,
    /// TCS translations of the 3D model [mm].
    pub displacements_mm: Vec<[f64; 3]>,
    pub solver: FitSettings,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        CalibrationSettings {
            law: Law::Funk,
            displacements_mm: PAPER_DISPLACEMENTS_MM.to_vec(),
            solver: FitSettings::default(),
        }
    }
}

/// The targets and the per-ligament fits of one atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    pub targets: Targets,
    pub fits: Vec<FitReport>,
}

impl Calibration {
    /// Planar [A, B] per ligament, in atlas order.
    pub fn params(&self) -> Vec<[f64; 2]> {
        self.fits.iter().map(|f| [f.a, f.b]).collect()
    }
}

/// Computes the 3D targets and fits every ligament from its literature values.
pub fn calibrate(atlas: &Atlas, settings: &CalibrationSettings) -> Result<Calibration> {
    let targets = Targets::compute(atlas, settings.law, &settings.displacements_mm);
    let fits = targets
        .ligaments
        .iter()
        .zip(&atlas.ligaments)
        .map(|(t, spec)| fit_ligament(t, settings.law, [spec.a, spec.b], &settings.solver))
        .collect::<Result<Vec<_>>>()?;
    Ok(Calibration { targets, fits })
}

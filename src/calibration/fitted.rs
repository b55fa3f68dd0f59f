//! fitted.json: a calibrated planar model, self-contained (it embeds its atlas) so that
//! `talus sweep` and other tools can re-load it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ligament::FitReport;
use super::{Calibration, CalibrationSettings};
use crate::error::{rule, Error, Result};
use crate::geometry::atlas::Atlas;
use crate::io::stamp::{Layout, TALUS_VERSION};
use crate::model::law::Law;

/// Version of the fitted.json layout; bumped on any incompatible change. 2: the fits' keys are
/// the CSV's column names (`A_n`, `A_se_n`, `start_A_n`…) and their statistics carry `dof`,
/// `aicc` and `caveat`; version 1 files are still read.
pub const SCHEMA_VERSION: u32 = 2;

/// The layout of fitted.json.
pub const LAYOUT: Layout = Layout { name: "fitted", version: SCHEMA_VERSION };

/// A calibrated planar model as written to fitted.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FittedModel {
    /// Version of this layout ([`SCHEMA_VERSION`]).
    schema_version: u32,
    /// The talus that wrote the file.
    talus_version: String,
    /// The ligament law the fits are for.
    law: Law,
    /// The settings the calibration ran with.
    calibration: CalibrationSettings,
    /// Mean over ligaments of the peak 3D force under the displacements \[N\].
    mean_peak_force_3d_n: f64,
    /// The per-ligament fits, in atlas order.
    ligaments: Vec<FitReport>,
    /// The atlas (possibly modified by an experiment) that was calibrated.
    atlas: Atlas,
}

/// A fitted model is read, never edited: every fit in it can be used, and its fits belong to
/// its atlas and settings ([`FittedModel::new`], [`FittedModel::from_file`] check both).
impl FittedModel {
    /// The ligament law the fits are for.
    pub fn law(&self) -> Law {
        self.law
    }

    /// The settings the calibration ran with (law, displacements, solver).
    pub fn settings(&self) -> &CalibrationSettings {
        &self.calibration
    }

    /// The per-ligament fits, in atlas order: A \[N\], B, their statistics and termination.
    pub fn fits(&self) -> &[FitReport] {
        &self.ligaments
    }

    /// The atlas (possibly modified by an experiment) that was calibrated.
    pub fn atlas(&self) -> &Atlas {
        &self.atlas
    }

    /// Mean over ligaments of the peak 3D force under the displacements \[N\].
    pub fn mean_peak_force_3d_n(&self) -> f64 {
        self.mean_peak_force_3d_n
    }

    /// The talus that wrote it, and its layout version ([`SCHEMA_VERSION`]).
    pub fn written_by(&self) -> (&str, u32) {
        (&self.talus_version, self.schema_version)
    }
}

impl FittedModel {
    /// Calibrates `atlas` with `settings` (3D targets, then Eq. 10 per ligament) and keeps the
    /// result: the one call from an atlas to a model that statics can solve.
    pub fn calibrated(atlas: &Atlas, settings: &CalibrationSettings) -> Result<FittedModel> {
        FittedModel::new(atlas, settings, &super::calibrate(atlas, settings)?)
    }

    /// Bundles a calibration with its atlas and settings; Err naming the first ligament whose
    /// fit cannot be used (not converged, non-physical), so a fitted model is always usable.
    pub fn new(atlas: &Atlas, settings: &CalibrationSettings, calibration: &Calibration) -> Result<FittedModel> {
        FittedModel::with_atlas(atlas.clone(), settings, calibration)
    }

    /// As [`FittedModel::new`], keeping `atlas` itself rather than a copy.
    pub fn with_atlas(atlas: Atlas, settings: &CalibrationSettings, calibration: &Calibration) -> Result<FittedModel> {
        if let Some(bad) = calibration.fits.iter().find(|f| !f.status.usable()) {
            return Err(Error::UnusableFit {
                ligament: bad.name.clone(),
                a: bad.a,
                b: bad.b,
                reason: format!("{} ({})", bad.status.text(), bad.termination.text),
            });
        }
        Ok(FittedModel {
            schema_version: SCHEMA_VERSION,
            talus_version: TALUS_VERSION.to_string(),
            law: settings.law,
            calibration: settings.clone(),
            mean_peak_force_3d_n: calibration.targets.mean_peak_force_3d(),
            ligaments: calibration.fits.clone(),
            atlas,
        })
    }

    /// Reads fitted.json and checks its version, its atlas and that every ligament is fitted.
    pub fn from_file(path: impl AsRef<Path>) -> Result<FittedModel> {
        let path = path.as_ref();
        let text = crate::io::read_text(path, "fitted-model JSON")?;
        let model: FittedModel = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.to_path_buf(),
            format: "fitted-model JSON",
            message: e.to_string(),
        })?;
        let bad = |entry: &str, field: &str, value: String, reason: &str| Error::Invalid {
            path: path.to_path_buf(),
            entry: entry.into(),
            field: field.into(),
            value,
            reason: reason.into(),
        };
        if !(1..=SCHEMA_VERSION).contains(&model.schema_version) {
            return Err(bad(
                "fitted model",
                "schema_version",
                model.schema_version.to_string(),
                &format!("this talus reads schema versions 1 to {SCHEMA_VERSION}"),
            ));
        }
        model.atlas.validate(path)?;
        let names: Vec<&str> = model.atlas.ligaments.iter().map(|l| l.name.as_str()).collect();
        let fitted: Vec<&str> = model.ligaments.iter().map(|l| l.name.as_str()).collect();
        if names != fitted {
            return Err(bad(
                "fitted model",
                "ligaments",
                format!("{fitted:?}"),
                &format!("must list the atlas ligaments {names:?} in order"),
            ));
        }
        for l in &model.ligaments {
            let entry = format!("ligament {:?}", l.name);
            if !rule::positive(l.a) {
                return Err(bad(&entry, "A", l.a.to_string(), rule::POSITIVE));
            }
            if !rule::positive(l.b) {
                return Err(bad(&entry, "B", l.b.to_string(), rule::POSITIVE));
            }
            if !l.status.usable() {
                return Err(bad(&entry, "status", l.status.text().to_string(), "this fit cannot be used"));
            }
        }
        Ok(model)
    }

    /// Writes fitted.json (pretty, stable key order, a final newline).
    pub fn to_json(&self) -> String {
        format!("{}\n", serde_json::to_string_pretty(self).expect("a fitted model always serialises"))
    }
}

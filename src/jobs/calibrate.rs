//! `talus calibrate`: an atlas's 3D targets and planar fits (Eq. 10), written as fitted.json
//! and, named after it, its two tables.

use std::path::{Path, PathBuf};

use super::refuse_input_as_output;
use crate::calibration::fitted::FittedModel;
use crate::calibration::{calibrate, Calibration, CalibrationSettings};
use crate::error::{Error, Result};
use crate::formats::{layouts, tables};
use crate::geometry::atlas::Atlas;
use crate::io::stamp::Sidecar;
use crate::io::write_atomic;
use crate::model::law::Law;

/// What a calibration computed and wrote.
#[derive(Debug)]
pub struct CalibrateOutcome {
    /// The atlas read.
    pub atlas: Atlas,
    /// The law fitted.
    pub law: Law,
    /// Its targets and fits.
    pub calibration: Calibration,
    /// The fitted model written to fitted.json, or why a fit cannot be used (the tables were
    /// written all the same, to say why).
    pub fitted: Result<FittedModel>,
}

impl CalibrateOutcome {
    /// The atlas and law, the mean peak 3D force and the fits' table (`atlas_path` names the atlas).
    pub fn report(&self, atlas_path: &Path) -> String {
        format!(
            "{} ({}), law {}\nmean peak 3D force {:.2} N\n{}",
            self.atlas.meta.name,
            atlas_path.display(),
            self.law.formula(),
            self.calibration.targets.mean_peak_force_3d(),
            crate::report::text::fit_table(&self.calibration.fits, "")
        )
    }
}

/// Calibrates the atlas at `atlas_path` with `settings` and writes [`calibration_files`]`(out)`.
pub fn calibrate_to(atlas_path: &Path, settings: &CalibrationSettings, out: &Path) -> Result<CalibrateOutcome> {
    let files = calibration_files(out)?;
    let outputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    refuse_input_as_output(&outputs, &[atlas_path])?;
    let atlas = Atlas::from_file(atlas_path)?;
    let calibration =
        calibrate(&atlas, settings).map_err(|e| e.within(format!("calibrating {}", atlas_path.display())))?;
    let fitted = match write_calibration(out, &atlas, settings, &calibration) {
        Err(e) if matches!(e.root(), Error::Io { .. } | Error::File { .. } | Error::Folder { .. }) => return Err(e),
        fitted => fitted,
    };
    Ok(CalibrateOutcome { atlas, law: settings.law, calibration, fitted })
}

/// The files a calibration into `out` writes: `out` (fitted.json), then, named after it, the
/// fits (its stem .csv), the targets (stem_targets.csv) and the two tables' sidecars.
pub fn calibration_files(out: &Path) -> Result<[PathBuf; 5]> {
    if out.extension().is_none_or(|e| e != "json") {
        return Err(Error::argument("calibrate", "out", out.display(), "the fitted model is a .json file"));
    }
    let fits = out.with_extension("csv");
    let stem = out.file_stem().map_or("fitted".into(), |s| s.to_string_lossy().into_owned());
    let targets = out.with_file_name(format!("{stem}_targets.csv"));
    let [fits_sidecar, targets_sidecar] = [Sidecar::path_of(&fits), Sidecar::path_of(&targets)];
    Ok([out.to_path_buf(), fits, targets, fits_sidecar, targets_sidecar])
}

/// Writes a calibration (see [`calibration_files`]): the two tables always, so that a fit that
/// cannot be used is explained, and fitted.json when every fit can be used (else the error
/// says why and where the tables are). Returns the fitted model.
pub fn write_calibration(
    out: &Path,
    atlas: &Atlas,
    settings: &CalibrationSettings,
    calibration: &Calibration,
) -> Result<FittedModel> {
    let [json, fits, targets, ..] = calibration_files(out)?;
    Sidecar::write(&fits, &tables::fitted_csv(&calibration.fits), layouts::FITS)?;
    Sidecar::write(&targets, &tables::targets_csv(&calibration.targets), layouts::TARGETS)?;
    let fitted = FittedModel::new(atlas, settings, calibration)
        .map_err(|e| e.within(format!("no {} written; see {}", json.display(), fits.display())))?;
    write_atomic(&json, fitted.to_json().as_bytes())?;
    Ok(fitted)
}

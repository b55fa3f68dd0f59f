//! The layout of every file a job writes, as its manifest.json records it: a JSON file names its
//! JSON Schema (`schemas/NAME.schema.json`, from [`json_schemas`]), a CSV table the version of
//! its columns. A layout's version is bumped on any incompatible change.

use crate::io::stamp::{Layout, SIDECAR};

/// SIM.csv, SIM_parent.csv, a batch's SUBJECT/SIM.csv: one row per load step. Version 2 adds
/// `unstable`, `fx_n` and `fy_n` and reads `stable` and `min_eigenvalue` under angle control as
/// the rig holds the joint (the translations' stiffness).
pub const SWEEP: Layout = Layout { name: "sweep", version: 2 };
/// fitted.csv, SIM_fitted.csv: one row per ligament fit.
pub(crate) const FITS: Layout = Layout { name: "fits", version: 1 };
/// targets.csv, SIM_targets.csv: one row per ligament and displacement.
pub(crate) const TARGETS: Layout = Layout { name: "targets", version: 1 };
/// spatial/NAME.csv of a run (and of a batch's subject): one row per value of a spatial sweep.
/// Version 2: `prescribed_n` for a force's sweep, `residual` and `accepted` after the angles,
/// `contact_force_n`, `method` before `reason`, and `unstable`.
pub(crate) const SPATIAL_SWEEP: Layout = Layout { name: "spatial-sweep", version: 2 };
/// A study's samples.csv: one row per sample.
pub(crate) const SAMPLES: Layout = Layout { name: "samples", version: 1 };
/// A batch's batch.csv: one row per subject.
pub(crate) const BATCH: Layout = Layout { name: "batch", version: 1 };
/// measured.csv: a user's measurements, as `talus plot --measured` validated them.
pub(crate) const MEASURED: Layout = Layout { name: "measured", version: 1 };
/// The study tables: oat.csv, monte_carlo.csv, morris.csv, sobol.csv, sobol_s2.csv, local.csv.
pub(crate) const METHOD_TABLES: [Layout; 6] = [
    Layout { name: "oat", version: 1 },
    Layout { name: "local", version: 1 },
    Layout { name: "monte_carlo", version: 1 },
    Layout { name: "morris", version: 1 },
    Layout { name: "sobol", version: 1 },
    Layout { name: "sobol_s2", version: 1 },
];

/// The layout of the file at `path` (relative, with `/`) in the folder of a job of kind `job`
/// (`run`, `study`, `batch`, `identify`); None for a figure, report.md, an .osim model or an
/// atlas TOML. An experiment's simulation names cannot take the tables' names
/// (`crate::experiment::taken_file_name`), so every other CSV of a run is a sweep.
pub fn layout(job: &str, path: &str) -> Option<Layout> {
    let (folder, name) = path.rsplit_once('/').unwrap_or(("", path));
    let (stem, ext) = name.rsplit_once('.')?;
    let fitted = stem == "fitted" || stem.ends_with("_fitted");
    let targets = stem == "targets" || stem.ends_with("_targets");
    Some(match (job, folder, ext) {
        (_, "", "json") if stem == "manifest" => crate::io::job::LAYOUT,
        ("run" | "batch", _, "json") if fitted => crate::calibration::fitted::LAYOUT,
        ("run", "", "json") if stem == "summary" => crate::experiment::summary::LAYOUT,
        ("run", "", "csv") if stem == "measured" => MEASURED,
        ("run", "", "csv") if fitted => FITS,
        ("run", "", "csv") if targets => TARGETS,
        ("run", "", "csv") => SWEEP,
        ("run", crate::experiment::spatial::FOLDER, "csv") => SPATIAL_SWEEP,
        ("run", crate::experiment::spatial::FOLDER, "json") if stem == "summary" => crate::experiment::spatial::LAYOUT,
        ("batch", "", "csv") if stem == "batch" => BATCH,
        ("batch", f, "csv") if f.ends_with(&format!("/{}", crate::experiment::spatial::FOLDER)) => SPATIAL_SWEEP,
        ("batch", _, "csv") => SWEEP,
        ("study", "", "json") if stem == "summary" => crate::studies::SUMMARY_LAYOUT,
        ("study", "", "json") if stem == "study" => crate::studies::RECORD_LAYOUT,
        ("study", "", "json") if stem == "shard" => crate::studies::SHARD_LAYOUT,
        ("study", "", "csv") if stem == "samples" => SAMPLES,
        ("study", "", "csv") => *METHOD_TABLES.iter().find(|l| l.name == stem)?,
        ("study", super::study::SALIB_DIR, "json") if stem == "problem" => super::study::SALIB_PROBLEM,
        ("identify", "", "json") if stem == "identify" => crate::identify::LAYOUT,
        _ => return None,
    })
}

/// The JSON Schema (draft 2020-12) of every JSON file talus writes, with its layout; the
/// descriptions are the fields' doc comments, as plain text.
pub fn json_schemas() -> Vec<(Layout, schemars::Schema)> {
    use schemars::schema_for;
    let mut all = vec![
        (crate::calibration::fitted::LAYOUT, schema_for!(crate::calibration::fitted::FittedModel)),
        (crate::experiment::summary::LAYOUT, schema_for!(crate::experiment::summary::Summary)),
        (crate::io::job::LAYOUT, schema_for!(crate::io::job::Manifest)),
        (crate::experiment::spatial::LAYOUT, schema_for!(crate::experiment::spatial_summary::SpatialSummary)),
        (crate::studies::SUMMARY_LAYOUT, schema_for!(crate::studies::StudySummary)),
        (crate::studies::RECORD_LAYOUT, schema_for!(crate::studies::StudyRecord)),
        (crate::studies::SHARD_LAYOUT, schema_for!(crate::studies::ShardSummary)),
        (crate::calibration::tensile::LAYOUT, schema_for!(crate::calibration::tensile::LawFitReport)),
        (crate::identify::LAYOUT, schema_for!(crate::identify::IdentifyReport)),
        (super::study::SALIB_PROBLEM, schema_for!(super::study::SalibProblem)),
        (SIDECAR, schema_for!(crate::io::stamp::Sidecar)),
    ];
    for (layout, schema) in &mut all {
        if let Some(map) = schema.as_object_mut() {
            let mut value = serde_json::Value::Object(std::mem::take(map));
            plain_descriptions(&mut value);
            if let serde_json::Value::Object(plain) = value {
                *map = plain;
            }
        }
        schema.insert(
            "$comment".into(),
            format!("talus layout `{}`, version {}, generated from talus's types", layout.name, layout.version).into(),
        );
    }
    all
}

/// Doc comments escape brackets for rustdoc (`\[N\]`) and wrap lines: a schema's reader
/// gets `[N]` and one line.
fn plain_descriptions(value: &mut serde_json::Value) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, v) in map.iter_mut() {
                match v {
                    serde_json::Value::String(s) if key == "description" => {
                        *s = s.replace("\\[", "[").replace("\\]", "]").replace('\n', " ");
                    }
                    _ => plain_descriptions(v),
                }
            }
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(plain_descriptions),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_of_a_run_has_its_layout_and_figures_have_none() {
        let cases = [
            ("run", "fitted.json", Some("fitted")),
            ("run", "sim3_fitted.json", Some("fitted")),
            ("run", "sim3_fitted.csv", Some("fits")),
            ("run", "sim3_targets.csv", Some("targets")),
            ("run", "sim2_parent.csv", Some("sweep")),
            ("run", "summary.json", Some("summary")),
            ("run", "manifest.json", Some("manifest")),
            ("run", "figures/fig4.svg", None),
            ("run", "report.md", None),
            ("run", "fitted.osim", None),
            ("batch", "s01/fitted.json", Some("fitted")),
            ("batch", "s01/sim1.csv", Some("sweep")),
            ("batch", "batch.csv", Some("batch")),
            ("study", "summary.json", Some("study-summary")),
            ("study", "sobol_s2.csv", Some("sobol_s2")),
            ("study", "salib/problem.json", Some("salib-problem")),
            ("study", "salib/X.txt", None),
            ("study", "figures/x.csv", None),
            ("identify", "identify.json", Some("identify")),
            ("identify", "atlas.toml", None),
        ];
        for (job, path, expected) in cases {
            assert_eq!(layout(job, path).map(|l| l.name), expected, "{job} {path}");
        }
    }

    #[test]
    fn layouts_have_one_name_each() {
        let mut names: Vec<&str> = json_schemas().iter().map(|(l, _)| l.name).collect();
        names.extend([SWEEP, FITS, TARGETS, SAMPLES, BATCH, MEASURED].map(|l| l.name));
        names.extend(METHOD_TABLES.map(|l| l.name));
        let all = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all);
    }
}

//! The layouts of talus's files: the JSON Schemas committed in schemas/ are the ones talus's
//! types generate (a change of a JSON output's keys shows in review as a change of its schema,
//! with its layout version; `TALUS_WRITE_SCHEMAS=1 cargo test --release --test schema` rewrites
//! them), and fitted.json of schema version 1 (before the keys took the CSV's column names)
//! still loads, with the same fits as the version 2 file the same run writes now.

use std::path::Path;

use talus::formats::layouts::json_schemas;
use talus::FittedModel;

#[test]
fn a_schema_1_fitted_model_reads_as_the_schema_2_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let old = FittedModel::from_file(root.join("tests/data/fitted_schema1.json")).unwrap();
    // The same atlas calibrated now, with the settings the old file records.
    let calibration = talus::calibrate(old.atlas(), old.settings()).unwrap();
    let new = FittedModel::new(old.atlas(), old.settings(), &calibration).unwrap();
    assert_eq!((old.written_by().1, new.written_by().1), (1, 2));
    assert_eq!(old.atlas(), new.atlas());
    for (o, n) in old.fits().iter().zip(new.fits()) {
        assert_eq!(
            (o.a, o.b, o.std_error_a, o.std_error_b, o.correlation_ab, o.start_a, o.start_b),
            (n.a, n.b, n.std_error_a, n.std_error_b, n.correlation_ab, n.start_a, n.start_b),
            "{}",
            o.name
        );
    }
    let text = std::fs::read_to_string(root.join("results/paper/fitted.json")).unwrap();
    for key in
        ["\"A_n\"", "\"A_se_n\"", "\"B_se\"", "\"corr_AB\"", "\"start_A_n\"", "\"start_B\"", "\"aicc\"", "\"dof\""]
    {
        assert!(text.contains(key), "{key}");
    }
}

#[test]
fn committed_schemas_are_the_generated_ones() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas");
    let write = std::env::var_os("TALUS_WRITE_SCHEMAS").is_some();
    let mut stale = Vec::new();
    let mut names = Vec::new();
    for (layout, schema) in json_schemas() {
        let text = format!("{}\n", serde_json::to_string_pretty(&schema).unwrap());
        let file = format!("{}.schema.json", layout.name);
        let path = dir.join(&file);
        if write {
            std::fs::write(&path, &text).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(file.clone());
        }
        names.push(file);
    }
    let mut committed: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    committed.sort();
    names.sort();
    assert_eq!(committed, names, "schemas/ holds exactly one schema per JSON layout");
    assert!(
        stale.is_empty(),
        "{stale:?} differ from what talus generates: run TALUS_WRITE_SCHEMAS=1 cargo test --release --test schema and review the change (bump the layout's version if it is incompatible)"
    );
}

#[test]
fn every_table_and_json_file_of_the_committed_runs_has_its_layout_in_the_manifest() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for run in ["results/paper", "results/angle_sim2"] {
        let text = std::fs::read_to_string(root.join(run).join("manifest.json")).unwrap();
        let manifest: talus::io::job::Manifest = serde_json::from_str(&text).unwrap();
        assert_eq!(manifest.schema_version, talus::io::job::LAYOUT.version);
        let mut described = 0;
        for o in &manifest.outputs {
            let table = o.path.ends_with(".csv") || o.path.ends_with(".json");
            assert_eq!(o.schema.is_some(), table, "{run}/{}", o.path);
            assert_eq!(o.schema_version.is_some(), table, "{run}/{}", o.path);
            described += usize::from(table);
            if o.path.ends_with(".json") {
                let file: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(root.join(run).join(&o.path)).unwrap()).unwrap();
                assert_eq!(file["schema_version"], o.schema_version.unwrap(), "{run}/{}", o.path);
                assert_eq!(file["talus_version"], env!("CARGO_PKG_VERSION"), "{run}/{}", o.path);
            }
        }
        assert!(described >= 6, "{run}: {described}");
    }
}

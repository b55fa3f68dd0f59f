//! Every job of the CLI run from Rust through `talus::jobs`, without the binary: each outcome
//! checked against what the same inputs give another way (the in-memory pipeline, an
//! unsharded run, a round trip), and every refusal carrying its actions as data, in words that
//! name no command-line option.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use talus::error::{Action, Error};
use talus::experiment::{run_experiment, Experiment, SimulationSpec};
use talus::io::job::Reuse;
use talus::io::progress::{Cancel, Progress};
use talus::jobs::{self, Folder};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::sweep::SweepSpec;
use talus::studies::{Overrides, Samples, Shard, Study};

use crate::support::folder::hashes;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A study file in `dir` from a bundled one, its experiment named by absolute path.
fn study_file(dir: &Path, bundled: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments").join(bundled)).unwrap().replace(
        "experiment = \"study_base.toml\"",
        &format!("experiment = {:?}", root().join("experiments/study_base.toml")),
    );
    let path = dir.join(bundled);
    std::fs::write(&path, text).unwrap();
    path
}

fn actions(e: &Error) -> &'static [Action] {
    match e.root() {
        Error::Folder { actions, .. } => actions,
        other => panic!("not a folder refusal: {other}"),
    }
}

#[test]
fn run_writes_the_folder_of_the_in_memory_pipeline_and_refuses_another_jobs_folder() {
    let dir = tempfile::tempdir().unwrap();
    let path = root().join("experiments/paper.toml");
    let experiment = Experiment::from_file(&path).unwrap();
    let out = dir.path().join("paper");
    let run = jobs::run::run(&experiment, &path, &Folder::new(&out), false).unwrap();
    let memory = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    assert_eq!(run.summary, talus::experiment::summary::summary(&experiment, &memory));
    assert!(run.result.failures().is_empty());
    let written = talus::formats::read_summary(&out).unwrap();
    assert_eq!(written, run.summary);
    // The same job replaces its files; another job's folder is refused with its choices.
    jobs::run::run(&experiment, &path, &Folder::new(&out), false).unwrap();
    // The bundled atlases, copied: the folder the test reads is its own.
    let atlases = dir.path().join("atlases");
    std::fs::create_dir(&atlases).unwrap();
    for entry in std::fs::read_dir(root().join("atlas_geometry")).unwrap() {
        let file = entry.unwrap().path();
        std::fs::copy(&file, atlases.join(file.file_name().unwrap())).unwrap();
    }
    let e = jobs::batch::batch(&atlases, None, &Folder::new(&out), &Default::default()).unwrap_err();
    assert_eq!(actions(&e), [Action::Elsewhere, Action::Force]);
    assert!(!e.chain().contains("--"), "{}", e.chain());
    let forced = Folder::new(&out).with_reuse(Reuse::Force);
    // A batch cancelled before it starts computes and writes nothing, and says so.
    let cancel = Cancel::new();
    cancel.raise();
    let stopped = jobs::batch::BatchOptions { cancel: Some(cancel), ..Default::default() };
    let e = jobs::batch::batch(&atlases, None, &forced, &stopped).unwrap_err();
    assert!(matches!(e, Error::Interrupted { done: 0, resumable: false, .. }), "{e}");
    assert!(e.to_string().contains("nothing was written") && !out.join("batch.csv").exists(), "{e}");
    let count = Arc::new(Count::default());
    let options = jobs::batch::BatchOptions { progress: Some(count.clone()), ..Default::default() };
    let batch = jobs::batch::batch(&atlases, None, &forced, &options).unwrap_or_else(|e| panic!("{}", e.chain()));
    assert!(batch.failed().is_empty() && batch.partial().is_empty(), "{:?}", batch.failed());
    let subjects = std::fs::read_dir(&atlases).unwrap().count();
    assert_eq!(batch.subjects.len(), subjects);
    assert_eq!((count.total.load(Ordering::Relaxed), count.done.load(Ordering::Relaxed)), (subjects, subjects));
    assert_eq!(count.finished.load(Ordering::Relaxed), 1);
    let table = std::fs::read_to_string(out.join("batch.csv")).unwrap();
    assert_eq!(table.lines().count(), batch.subjects.len() + 1);
}

#[test]
fn calibrate_sweep_fit_law_and_export_import_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let atlas_path = root().join("atlas_geometry/borucka2019.toml");
    let settings = talus::CalibrationSettings::default();
    let fitted_path = dir.path().join("f.json");
    let c = jobs::calibrate::calibrate_to(&atlas_path, &settings, &fitted_path).unwrap();
    let fitted = c.fitted.unwrap();
    assert_eq!(std::fs::read_to_string(&fitted_path).unwrap(), fitted.to_json());
    for f in jobs::calibrate::calibration_files(&fitted_path).unwrap() {
        assert!(f.exists(), "{}", f.display());
    }
    // The output named as the input is refused before anything is computed.
    let e = jobs::calibrate::calibrate_to(&fitted_path, &settings, &fitted_path).unwrap_err();
    assert_eq!(actions(&e), [Action::Elsewhere]);
    let e = jobs::calibrate::calibrate_to(&atlas_path, &settings, &dir.path().join("f.txt")).unwrap_err();
    assert!(matches!(e, Error::Argument { job: "calibrate", option: "out", .. }), "{e}");

    // The sweep of the written model is the sweep of the model in memory.
    let spec = SimulationSpec::moment("sweep", -5.0, 5.0, 51);
    let csv = dir.path().join("s.csv");
    let s = jobs::sweep::sweep_fitted(&fitted_path, &spec, Some(&csv)).unwrap();
    let model = talus::PlanarModel::from_fitted(&fitted).unwrap();
    let memory =
        talus::sweep(&model, &SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 }, &EquilibriumSolver::new()).unwrap();
    assert_eq!(std::fs::read(&csv).unwrap(), talus::formats::tables::sweep_csv(&model, &memory));
    assert_eq!(s.csv(), std::fs::read(&csv).unwrap());
    let bad = SimulationSpec::moment("sweep", f64::NAN, 5.0, 51);
    assert!(jobs::sweep::sweep_fitted(&fitted_path, &bad, None).is_err());

    // fit-law on points of a known Funk law finds it back.
    let (a, b) = (2.5, 30.0);
    let mut text = String::from("strain,force_n\n");
    for k in 1..=20 {
        let e = 0.005 * k as f64;
        text.push_str(&format!("{e},{}\n", a * (b * e).exp_m1()));
    }
    let data = dir.path().join("data.csv");
    std::fs::write(&data, text).unwrap();
    let report_path = dir.path().join("fit.json");
    let options = jobs::fit_law::LawFitOptions::default();
    let fit = jobs::fit_law::fit_law_csv(&data, &options, Some(&report_path)).unwrap();
    assert!((fit.report.fit.a - a).abs() < 1e-8 * a && (fit.report.fit.b - b).abs() < 1e-8 * b, "{:?}", fit.report.fit);
    assert!(report_path.exists());
    let absolute = jobs::fit_law::LawFitOptions { absolute_sigma: true, ..options };
    let e = jobs::fit_law::fit_law_csv(&data, &absolute, None).unwrap_err();
    assert!(matches!(e, Error::Argument { option: "absolute_sigma", .. }), "{e}");

    // export-osim, then import-osim: the atlas comes back to the digits the model keeps.
    let exported = jobs::osim::export_osim(&fitted_path, None).unwrap();
    assert_eq!(exported.len(), 1);
    assert_eq!(exported[0].planar, dir.path().join("f.osim"));
    let back = dir.path().join("back.toml");
    let options = talus::geometry::osim::ImportOptions::default();
    let imported = jobs::osim::import_osim(&exported[0].spatial, &back, &options).unwrap();
    assert_eq!(imported.atlas.ligaments.len(), fitted.atlas().ligaments.len());
    for (x, y) in imported.atlas.ligaments.iter().zip(&fitted.atlas().ligaments) {
        for k in 0..3 {
            assert!((x.tfs[k] - y.tfs[k]).abs() < 1e-9 && (x.tcs[k] - y.tcs[k]).abs() < 1e-9, "{}", x.name);
        }
    }
    assert_eq!(talus::Atlas::from_file(&back).unwrap().ligaments.len(), imported.atlas.ligaments.len());
    let e = jobs::osim::export_osim(dir.path(), None).unwrap_err();
    assert!(matches!(e, Error::Argument { job: "export-osim", option: "out", .. }), "{e}");
}

/// Counts what a study reports.
#[derive(Default)]
struct Count {
    total: AtomicUsize,
    done: AtomicUsize,
    finished: AtomicUsize,
}

impl Progress for Count {
    fn start(&self, total: usize, done: usize) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }
    fn advance(&self, items: usize) {
        self.done.fetch_add(items, Ordering::Relaxed);
    }
    fn finish(&self) {
        self.finished.fetch_add(1, Ordering::Relaxed);
    }
}

#[test]
fn a_study_in_shards_merges_into_the_whole_study_and_reports_its_progress() {
    let dir = tempfile::tempdir().unwrap();
    let path = study_file(dir.path(), "monte_carlo.toml");
    let overrides = Overrides { samples: Samples::Count(24), ..Overrides::default() };
    let study = Study::from_file(&path, &overrides).unwrap();
    let count = Arc::new(Count::default());
    let options = jobs::study::StudyOptions { progress: Some(count.clone()), ..Default::default() };
    let whole = dir.path().join("whole");
    let outcome = jobs::study::study(&study, &path, &Folder::new(&whole), &options).unwrap();
    let jobs::study::StudyOutcome::Whole(run) = outcome else { panic!("a whole study") };
    let summary = &run.summary;
    assert_eq!(run.rows.len(), 24);
    assert!(run.rows.iter().enumerate().all(|(i, r)| r.index == i));
    assert_eq!(summary.samples, 24);
    assert_eq!((count.total.load(Ordering::Relaxed), count.done.load(Ordering::Relaxed)), (24, 24));
    assert_eq!(count.finished.load(Ordering::Relaxed), 1);

    let mut shards = Vec::new();
    for k in [2, 1, 3] {
        let out = dir.path().join(format!("shard{k}"));
        let options = jobs::study::StudyOptions { shard: Some(Shard::new(k, 3).unwrap()), ..Default::default() };
        let outcome = jobs::study::study(&study, &path, &Folder::new(&out), &options).unwrap();
        let jobs::study::StudyOutcome::Shard(run) = outcome else { panic!("a shard") };
        let s = &run.summary;
        assert_eq!(run.rows.len(), s.end - s.first);
        assert_eq!((s.shard.index, s.total), (k, 24));
        shards.push(out);
    }
    let merged = dir.path().join("merged");
    let e = jobs::study::merge(&shards[..2], &Folder::new(&merged), None, false).unwrap_err();
    assert!(matches!(e.root(), Error::Argument { option: "shards", .. }), "{e}");
    let (_, merged_run) =
        jobs::study::merge(&shards, &Folder::new(&merged).with_reuse(Reuse::Force), None, false).unwrap();
    assert_eq!(merged_run.summary.samples, 24);
    assert_eq!(merged_run.rows, run.rows);
    assert_eq!(hashes(&merged), hashes(&whole));
    let e = jobs::study::merge(&shards, &Folder::new(&shards[0]), None, false).unwrap_err();
    assert_eq!(actions(&e), [Action::Elsewhere]);

    // A cancelled study stops, keeps its samples, and a resume completes the same study.
    let cancel = Cancel::new();
    cancel.raise();
    let big = Study::from_file(&path, &Overrides { samples: Samples::Count(1100), ..Overrides::default() }).unwrap();
    let stopped = dir.path().join("stopped");
    let options = jobs::study::StudyOptions { cancel: Some(cancel), threads: Some(2), ..Default::default() };
    let e = jobs::study::study(&big, &path, &Folder::new(&stopped), &options).unwrap_err();
    assert!(matches!(e, Error::Interrupted { done: 512, total: 1100, .. }), "{e}");
    let e = jobs::study::study(&big, &path, &Folder::new(&stopped), &Default::default()).unwrap_err();
    assert_eq!(actions(&e), [Action::Resume, Action::Force]);
    let resumed = Folder::new(&stopped).with_reuse(Reuse::Resume);
    let jobs::study::StudyOutcome::Whole(run) = jobs::study::study(&big, &path, &resumed, &Default::default()).unwrap()
    else {
        panic!("a whole study")
    };
    assert_eq!((run.summary.samples, run.computed_now), (1100, 1100 - 512));
    let e = jobs::study::study(
        &study,
        &path,
        &Folder::new(dir.path().join("x")),
        &jobs::study::StudyOptions { export_salib: true, ..Default::default() },
    )
    .unwrap_err();
    assert!(matches!(e, Error::Argument { option: "export_salib", .. }), "{e}");
}

#[test]
fn identify_plot_and_selftest_run_as_library_calls() {
    let dir = tempfile::tempdir().unwrap();
    let path = root().join("experiments/identify_paper.toml");
    let id = talus::identify::Identification::from_file(&path).unwrap();
    let out = dir.path().join("identify");
    let outcome = jobs::identify::identify(&id, &path, &Folder::new(&out)).unwrap();
    let record: serde_json::Value = serde_json::from_slice(&std::fs::read(&outcome.record).unwrap()).unwrap();
    assert_eq!(record, serde_json::to_value(&outcome.report).unwrap());
    assert_eq!(outcome.atlas_path.is_some(), outcome.report.termination.converged);
    if let Some(atlas) = &outcome.atlas_path {
        assert_eq!(std::fs::read_to_string(atlas).unwrap(), outcome.atlas.to_toml_string());
    }

    let run = dir.path().join("run");
    let experiment_path = root().join("experiments/paper.toml");
    let experiment = Experiment::from_file(&experiment_path).unwrap();
    jobs::run::run(&experiment, &experiment_path, &Folder::new(&run), false).unwrap();
    let figures = jobs::plot::plot(&run, None, None).unwrap();
    assert!(!figures.is_empty());
    for f in &figures {
        assert_eq!(f.file("png"), run.join("figures").join(format!("{}.png", f.figure.stem)));
        assert!(f.file("png").exists(), "{}", f.figure.stem);
    }
    let measured = dir.path().join("measured.csv");
    std::fs::write(&measured, "m_ext_nm,theta_deg\n1,5\n").unwrap();
    let e = jobs::plot::plot(&run, Some(&measured), Some("nope")).unwrap_err();
    assert!(matches!(e, Error::Argument { job: "plot", option: "simulation", .. }), "{e}");
    assert!(!e.chain().contains("--"), "{}", e.chain());

    let mgh = jobs::selftest::mgh().unwrap();
    assert!(
        mgh.rows.iter().all(|r| r.reached),
        "{:?}",
        mgh.rows.iter().filter(|r| !r.reached).map(|r| &r.name).collect::<Vec<_>>()
    );
}

/// No message of the library names a command-line option: the CLI adds its own words at the
/// edge. Read from the sources: a string literal with `--word` outside main.rs, tests and the
/// texts of written documents (a report, SALib's script) is a failure here.
#[test]
fn no_library_message_names_a_command_line_option() {
    // Cargo's own options, quoted in report.md for a reader who reruns an example.
    let documents = ["`cargo run --release --example"];
    let mut found = Vec::new();
    let mut files = Vec::new();
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out)
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p)
            }
        }
    }
    walk(&root().join("src"), &mut files);
    for file in files {
        let rel = file.strip_prefix(root()).unwrap().display().to_string();
        if rel == "src/main.rs" {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        for (n, line) in code.lines().enumerate() {
            if line.trim_start().starts_with("//") {
                continue;
            }
            let line = documents.iter().fold(line.to_string(), |l, d| l.replace(d, ""));
            for (i, _) in line.match_indices("--") {
                let after = &line[i + 2..];
                let inside_string = line[..i].matches('"').count() % 2 == 1;
                if inside_string && after.starts_with(|c: char| c.is_ascii_lowercase()) {
                    found.push(format!("{rel}:{}: {}", n + 1, line.trim()));
                }
            }
        }
    }
    assert!(found.is_empty(), "library strings that name a CLI option:\n{}", found.join("\n"));
}

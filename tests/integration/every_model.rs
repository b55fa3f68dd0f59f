//! Every job on every model: run, plot, batch, study and identify on a planar-only experiment
//! (paper.toml), a 6-DOF-only one (sprain.toml) and one with both (spatial.toml). Each job's
//! values are checked against the same values read another way: the run's summary against
//! the in-memory pipeline, a batch subject's cells against its own run, a study's sample
//! against a perturbed run, an identified atlas against a rerun of the target.

use std::path::{Path, PathBuf};

use talus::experiment::output::{Context, Output};
use talus::experiment::{run_experiment, Experiment};
use talus::identify::Identification;
use talus::jobs::{self, Folder};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::studies::analysis::SampleStatus;
use talus::studies::{Overrides, Samples, Study};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn experiment(name: &str) -> (PathBuf, Experiment) {
    let path = root().join("experiments").join(name);
    let e = Experiment::from_file(&path).unwrap_or_else(|e| panic!("{}", e.chain()));
    (path, e)
}

/// Two bundled atlases copied into `dir`: a batch of two subjects.
fn two_subjects(dir: &Path) -> PathBuf {
    let atlases = dir.join("atlases");
    std::fs::create_dir(&atlases).unwrap();
    for name in ["borucka2019.toml", "borucka2019-plausible.toml"] {
        std::fs::copy(root().join("atlas_geometry").join(name), atlases.join(name)).unwrap();
    }
    atlases
}

#[test]
fn run_and_plot_write_what_each_model_computed() {
    for (name, planar, spatial) in
        [("paper.toml", true, false), ("sprain.toml", false, true), ("spatial.toml", true, true)]
    {
        let dir = tempfile::tempdir().unwrap();
        let (path, e) = experiment(name);
        let out = dir.path().join("run");
        let run =
            jobs::run::run(&e, &path, &Folder::new(&out), false).unwrap_or_else(|e| panic!("{name}: {}", e.chain()));
        let memory = run_experiment(&e, &EquilibriumSolver::new()).unwrap();
        let names = |r: &talus::experiment::ExperimentResult| r.sweeps().map(|s| s.name()).collect::<Vec<_>>();
        assert_eq!(names(&run.result), names(&memory), "{name}");
        assert_eq!(!run.result.spatial.is_empty(), spatial, "{name}");
        assert_eq!(!run.result.simulations.is_empty(), planar, "{name}");
        assert_eq!(out.join("summary.json").exists(), planar, "{name}");
        assert_eq!(out.join("spatial/summary.json").exists(), spatial, "{name}");
        // plot redraws every model's figures from the files alone.
        let figures = jobs::plot::plot(&out, None, None).unwrap_or_else(|e| panic!("{name}: {}", e.chain()));
        assert!(!figures.is_empty(), "{name}");
        for f in &figures {
            assert!(f.file("svg").is_file() && f.file("png").is_file(), "{}", f.path.display());
        }
        let under = |folder: &Path| figures.iter().filter(|f| f.path.parent() == Some(folder)).count();
        assert_eq!(under(&out.join("spatial/figures")) > 0, spatial, "{name}");
        assert_eq!(under(&out.join("figures")) > 0, planar, "{name}");
        assert_eq!(under(&out.join("spatial/figures")) + under(&out.join("figures")), figures.len(), "{name}");
        assert_eq!(out.join("spatial/report.md").exists(), spatial, "{name}");
    }
}

#[test]
fn batch_reads_the_spatial_outputs_of_each_subject_from_its_own_run() {
    let dir = tempfile::tempdir().unwrap();
    let atlases = two_subjects(dir.path());
    for name in ["sprain.toml", "spatial.toml"] {
        let (_, e) = experiment(name);
        let out = dir.path().join(name);
        let batch = jobs::batch::batch(&atlases, Some(&e), &Folder::new(&out), &Default::default())
            .unwrap_or_else(|e| panic!("{name}: {}", e.chain()));
        assert!(batch.failed().is_empty(), "{name}: {:?}", batch.failed());
        let (header, rows) = &batch.table;
        let spatial: Vec<usize> = (0..header.len()).filter(|&k| header[k].starts_with("spatial.")).collect();
        assert!(!spatial.is_empty(), "{name}: {header:?}");
        for (subject, row) in batch.subjects.iter().zip(rows) {
            // The subject's own run of the experiment on its atlas gives the cells.
            let atlas = talus::Atlas::from_file(atlases.join(format!("{}.toml", subject.subject))).unwrap();
            let alone = Experiment { atlas, ..e.clone() };
            let result = run_experiment(&alone, &EquilibriumSolver::new()).unwrap();
            for &k in &spatial {
                let output: Output = header[k].parse().unwrap();
                let value = output
                    .value(&Context::new(&result, &alone.atlas))
                    .unwrap_or_else(|e| panic!("{}: {e:?}", header[k]));
                let cell: f64 =
                    row[k].parse().unwrap_or_else(|_| panic!("{} {}: {:?}", subject.subject, header[k], row[k]));
                assert_eq!(cell, value, "{} {}", subject.subject, header[k]);
            }
            let csv = out.join(&subject.subject).join("spatial");
            assert!(std::fs::read_dir(&csv).unwrap().count() > 0, "{}", csv.display());
        }
    }
}

#[test]
fn a_study_of_spatial_outputs_and_an_identification_from_a_spatial_target() {
    let dir = tempfile::tempdir().unwrap();
    let path = root().join("experiments/spatial_monte_carlo.toml");
    let study = Study::from_file(&path, &Overrides { samples: Samples::Count(16), ..Overrides::default() }).unwrap();
    let out = dir.path().join("mc");
    let jobs::study::StudyOutcome::Whole(run) =
        jobs::study::study(&study, &path, &Folder::new(&out), &Default::default())
            .unwrap_or_else(|e| panic!("{}", e.chain()))
    else {
        panic!("a whole study")
    };
    assert_eq!(run.rows.len(), 16);
    assert!(run.rows.iter().all(|r| r.outputs.iter().all(|v| v.is_finite())), "{:?}", run.rows[0]);
    // A sample's outputs are those of the whole experiment (every case, not only the ones the
    // outputs read) run on the atlas its samples.csv row describes.
    let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let header: Vec<&str> = samples.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = samples.lines().nth(4).unwrap().split(',').collect();
    let mut atlas = study.experiment.atlas.clone();
    for (p, parameter) in study.parameters.iter().enumerate() {
        let column = header.iter().position(|h| *h == format!("d:{parameter}")).unwrap();
        parameter.shift(&mut atlas, row[column].parse().unwrap(), &path).unwrap();
        assert_eq!(p, column - 3);
    }
    let alone = Experiment { atlas, ..study.experiment.clone() };
    let result = run_experiment(&alone, &EquilibriumSolver::new()).unwrap();
    for (output, value) in study.outputs.iter().zip(&run.rows[3].outputs) {
        assert_eq!(output.value(&Context::new(&result, &alone.atlas)).unwrap(), *value, "{output}");
    }

    let path = root().join("experiments/identify_spatial.toml");
    let id = Identification::from_file(&path).unwrap();
    let out = dir.path().join("identify");
    let outcome = jobs::identify::identify(&id, &path, &Folder::new(&out)).unwrap_or_else(|e| panic!("{}", e.chain()));
    assert!(outcome.report.termination.converged, "{:?}", outcome.report.termination);
    // The identified atlas, run again, turns the ankle by what identify.json says it does.
    let (_, sprain) = experiment("sprain.toml");
    let again = Experiment { atlas: outcome.atlas.clone(), ..sprain };
    let result = run_experiment(&again, &EquilibriumSolver::new()).unwrap();
    let target = &outcome.report.targets[0];
    let output: Output = target.output.parse().unwrap();
    let value = output.value(&Context::new(&result, &again.atlas)).unwrap();
    assert!((value - target.identified).abs() <= 1e-9 * value.abs(), "{value} vs {}", target.identified);
    assert!((target.identified - target.target).abs() < (target.atlas.unwrap() - target.target).abs());
}

/// A study whose output reads an unstable equilibrium keeps every sample, marks each partial
/// with the step named, and keeps the outputs read at stable steps.
#[test]
fn a_study_reading_an_unstable_equilibrium_keeps_its_samples_as_partial() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unstable.toml");
    let experiment = root().join("tests/data/unstable_inversion.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"unstable\"\nexperiment = {experiment:?}\nmethod = \"monte-carlo\"\nsamples = 6\nseed = 1\n\
             outputs = [\"spatial.inversion_ATF.inversion_deg_at.2\", \"spatial.inversion_ATF.inversion_deg_at.5\"]\n\
             [[parameter]]\npattern = \"CF.tcs.x\"\nscale = 0.1\n"
        ),
    )
    .unwrap();
    let study = Study::from_file(&path, &Overrides::default()).unwrap_or_else(|e| panic!("{}", e.chain()));
    let out = dir.path().join("out");
    let jobs::study::StudyOutcome::Whole(run) =
        jobs::study::study(&study, &path, &Folder::new(&out), &Default::default())
            .unwrap_or_else(|e| panic!("{}", e.chain()))
    else {
        panic!("a whole study")
    };
    assert_eq!((run.summary.samples, run.summary.partial, run.summary.failed), (6, 6, 0));
    for row in &run.rows {
        assert_eq!(row.status, SampleStatus::Partial);
        assert!(row.outputs[0].is_finite() && row.outputs[1].is_nan(), "{row:?}");
        assert!(row.message.contains("inversion_deg_at.5") && row.message.contains("unstable"), "{}", row.message);
    }
}

/// A 6-DOF-only identification with a measured laxity curve and anatomical priors read along a
/// spatial sagittal sweep, then its trade-off: the curve's points are targets, the length
/// changes are the spatial cables', and the trade-off scores each atlas by the targets (there
/// is no paper here) and by the priors, as identify.json reports them for the same atlas.
#[test]
fn a_spatial_identification_with_a_curve_and_anatomy_and_its_trade_off() {
    let dir = tempfile::tempdir().unwrap();
    let atlas = root().join("atlas_geometry/borucka2019-plausible.toml");
    std::fs::write(
        dir.path().join("laxity.toml"),
        format!(
            "name = \"laxity\"\natlas = {atlas:?}\n\
             [[spatial]]\nname = \"sagittal\"\naxis = \"plantarflexion\"\nfrom_nm = -5.0\nto_nm = 5.0\nsteps = 21\n\
             [[spatial]]\nname = \"inversion\"\naxis = \"inversion\"\nfrom_nm = 0.0\nto_nm = 5.0\nsteps = 11\n\
             plantarflexion_deg = [0.0]\nsections = [[\"ATF\"]]\n"
        ),
    )
    .unwrap();
    std::fs::write(dir.path().join("curve.csv"), "load,value\n1,6\n3,11\n5,15\n").unwrap();
    let path = dir.path().join("id.toml");
    std::fs::write(
        &path,
        "name = \"laxity_id\"\nexperiment = \"laxity.toml\"\nsolver = \"lm\"\nstarts = 1\nmax_iterations = 60\n\
         [[parameter]]\npattern = \"CF.tcs.*\"\nbound = 4.0\nprior_sigma = 2.0\n\
         [[curve]]\nfile = \"curve.csv\"\nsimulation = \"spatial.inversion_pf0_ATF\"\noutput = \"inversion_deg_at.X\"\n\
         [anatomy]\nsimulation = \"spatial.sagittal\"\nweight = 0.1\n",
    )
    .unwrap();
    let id = Identification::from_file(&path).unwrap_or_else(|e| panic!("{}", e.chain()));
    let outcome = jobs::identify::identify(&id, &path, &Folder::new(dir.path().join("id")))
        .unwrap_or_else(|e| panic!("{}", e.chain()));
    let report = &outcome.report;
    assert!(report.termination.converged, "{:?}", report.termination);
    let curve: Vec<&str> = report.targets.iter().map(|t| t.output.as_str()).collect();
    assert_eq!(
        curve,
        [
            "spatial.inversion_pf0_ATF.inversion_deg_at.1",
            "spatial.inversion_pf0_ATF.inversion_deg_at.3",
            "spatial.inversion_pf0_ATF.inversion_deg_at.5"
        ]
    );
    assert!(
        report.anatomy.iter().any(|a| a.output == "spatial.sagittal.length_change_dorsi.ATF"),
        "{:?}",
        report.anatomy
    );
    assert_eq!(report.sensitivities, Some(talus::experiment::sensitivity::DerivativeMethod::Exact));

    let out = dir.path().join("tradeoff");
    let t = jobs::tradeoff::tradeoff(&id, &path, &[0.1], std::slice::from_ref(&atlas), &Folder::new(&out), false)
        .unwrap_or_else(|e| panic!("{}", e.chain()));
    let (identified, reference) = (&t.points[0], &t.points[1]);
    assert_eq!((identified.rms_relative, identified.headline_within_5pct), (None, None));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-12);
    assert!(
        close(identified.targets_rms_relative, report.rms_relative_identified),
        "{identified:?} {}",
        report.rms_relative_identified
    );
    let worst = report.anatomy.iter().map(|a| a.z.abs()).fold(0.0, f64::max);
    assert!(close(identified.worst_abs_z, worst), "{} vs {worst}", identified.worst_abs_z);
    // The reference is the starting atlas: identify.json's values at the atlas.
    assert!(close(reference.targets_rms_relative, report.rms_relative_atlas.unwrap()));
    assert!(identified.targets_rms_relative < reference.targets_rms_relative);
    let table = std::fs::read_to_string(out.join("tradeoff.csv")).unwrap();
    assert!(
        table.starts_with("label,weight,converged,headline_within_5pct,rms_relative,targets_rms_relative,"),
        "{table}"
    );
}

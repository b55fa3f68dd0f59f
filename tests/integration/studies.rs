//! Studies and batches: parameter patterns, the paper's simulation #3 as a one-at-a-time case,
//! identical files for any thread count, resume after an interruption, failures kept.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::literal;

use talus::studies::analysis::Analysis;
use talus::studies::{run_study, Overrides, RunOptions, Samples, Study};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A study file next to the bundled experiments (so that its relative paths resolve).
fn study_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    let experiment = root().join("experiments/study_base.toml");
    std::fs::write(&path, format!("name = \"{name}\"\nexperiment = {:?}\n{body}", experiment.to_str().unwrap()))
        .unwrap();
    path
}

fn run(path: &Path, out: &Path, threads: usize, resume: bool) -> talus::studies::StudySummary {
    run_counted(path, out, threads, resume).0
}

/// [`run`], with how many samples the call computed.
fn run_counted(path: &Path, out: &Path, threads: usize, resume: bool) -> (talus::studies::StudySummary, usize) {
    let study = Study::from_file(path, &Overrides::default()).unwrap();
    let talus::studies::StudyRun { summary, computed_now: computed, .. } = run_study(
        &study,
        &RunOptions { out: out.to_path_buf(), threads: Some(threads), resume, progress: None, cancel: None },
    )
    .unwrap();
    talus::formats::study::write_study(out, &summary).unwrap();
    talus::report::draw_study(out, &summary).unwrap();
    (summary, computed)
}

#[test]
fn the_bundled_one_at_a_time_study_names_all_36_coordinates() {
    let study = Study::from_file(root().join("experiments/sensitivity_oat.toml"), &Overrides::default()).unwrap();
    assert_eq!(study.parameters.len(), 36);
    assert_eq!(study.design.len(), 73);
    assert_eq!(study.parameters[0].to_string(), "ATT.tfs.x");
    for name in ["monte_carlo", "sobol"] {
        Study::from_file(root().join(format!("experiments/{name}.toml")), &Overrides::default()).unwrap();
    }
}

#[test]
fn simulation_3_is_the_one_at_a_time_case_ptt_tfs_y_plus_1() {
    let dir = tempfile::tempdir().unwrap();
    let body = "method = \"one-at-a-time\"\noutputs = [\"sim2.dorsiflexion_deg\", \"sim2.plantarflexion_deg\", \"sim2.peak_force_n.PTT\"]\n\
                [[parameter]]\npattern = \"PTT.tfs.y\"\nscale = 1.0\n";
    let s = run(&study_file(dir.path(), "oat_ptt", body), &dir.path().join("out"), 2, false);
    let Analysis::OneAtATime { effects } = &s.analysis else { panic!() };
    // The paper experiment's sim3 is sim2 with PTT.tfs.y + 1, re-calibrated; run it on the
    // literature atlas that study_base.toml uses.
    let out = dir.path().join("paper");
    let paper = std::fs::read_to_string(root().join("experiments/paper.toml")).unwrap();
    let literature = root().join("atlas_geometry/borucka2019.toml");
    let paper: String = paper
        .lines()
        .map(|l| {
            if l.starts_with("atlas = ") {
                format!("atlas = {:?}", literature.to_str().unwrap())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let exp = dir.path().join("paper.toml");
    std::fs::write(&exp, paper).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["run", exp.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success());
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let sim3 = &summary["simulations"][2];
    let find = |o: &str| effects.iter().find(|e| e.output == o).unwrap();
    assert_eq!(find("sim2.dorsiflexion_deg").plus, sim3["dorsiflexion_deg"].as_f64().unwrap());
    assert_eq!(find("sim2.plantarflexion_deg").plus, sim3["plantarflexion_deg"].as_f64().unwrap());
    let ptt = sim3["ligaments"].as_array().unwrap().iter().find(|l| l["name"] == "PTT").unwrap();
    assert_eq!(find("sim2.peak_force_n.PTT").plus, ptt["peak_force_n"].as_f64().unwrap());
    assert!(
        dir.path().join("out/oat.csv").is_file()
            && dir.path().join("out/figures/tornado_sim2_dorsiflexion_deg.png").is_file()
    );
}

const MC: &str = "method = \"monte-carlo\"\nsamples = 600\nseed = 5\nbootstrap = 100\n\
                  outputs = [\"sim2.dorsiflexion_deg\", \"sim2.peak_contact_force_n\", \"fit.ATT.B\"]\n\
                  [[parameter]]\npattern = \"*.tfs.*\"\nscale = 1.0\n";

#[test]
fn identical_files_for_one_and_two_threads_and_after_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    let path = study_file(dir.path(), "mc", MC);
    let (one, two) = (dir.path().join("t1"), dir.path().join("t2"));
    run(&path, &one, 1, false);
    let s = run(&path, &two, 2, false);
    assert_eq!(s.evaluated, 600);
    for f in ["samples.csv", "summary.json", "monte_carlo.csv"] {
        assert_eq!(std::fs::read(one.join(f)).unwrap(), std::fs::read(two.join(f)).unwrap(), "{f} differs");
    }
    // Interrupt: keep the first 250 rows and half of the next, then resume.
    let full = std::fs::read_to_string(one.join("samples.csv")).unwrap();
    let lines: Vec<&str> = full.split_inclusive('\n').collect();
    let cut: String = lines[..251].concat() + &lines[251][..lines[251].len() / 2];
    std::fs::write(two.join("samples.csv"), cut).unwrap();
    let (_, computed) = run_counted(&path, &two, 2, true);
    assert_eq!(computed, 350);
    for f in ["samples.csv", "summary.json", "monte_carlo.csv"] {
        let (a, b) = (std::fs::read(one.join(f)).unwrap(), std::fs::read(two.join(f)).unwrap());
        // Identical, summary.json included: it does not say how often the study was interrupted.
        assert_eq!(a, b, "{f} differs after the resume");
    }
    // A resume with another seed is refused rather than mixing designs.
    let other = Study::from_file(&path, &Overrides { seed: Some(6), samples: Samples::AsFiled }).unwrap();
    let e = run_study(
        &other,
        &RunOptions { out: two.clone(), threads: Some(1), resume: true, progress: None, cancel: None },
    )
    .unwrap_err();
    assert!(e.to_string().contains("changed"), "{e}");
}

#[test]
fn a_failing_sample_is_kept_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    // Raising the male sphere by 2 mm makes it penetrate at neutral: the atlas check refuses
    // that sample (outside the model's domain), which is counted apart from failures.
    let body = "method = \"one-at-a-time\"\noutputs = [\"sim2.plantarflexion_deg\"]\n\
                [[parameter]]\npattern = \"medial.tcs_center.y\"\nscale = 2.0\n";
    let s = run(&study_file(dir.path(), "bad", body), &dir.path().join("out"), 2, false);
    assert_eq!((s.evaluated, s.failed, s.refused), (3, 0, 1));
    assert!(s.failures[0].1.contains("penetrate"), "{:?}", s.failures);
    let csv = std::fs::read_to_string(dir.path().join("out/samples.csv")).unwrap();
    assert!(csv.lines().nth(2).unwrap().contains(",refused,"));
}

#[test]
fn morris_and_sobol_studies_write_their_tables() {
    let dir = tempfile::tempdir().unwrap();
    for (name, method, samples, file) in [("m", "morris", 6, "morris.csv"), ("s", "sobol", 32, "sobol.csv")] {
        let body = format!(
            "method = \"{method}\"\nsamples = {samples}\nbootstrap = 50\noutputs = [\"sim2.plantarflexion_deg\"]\n\
             [[parameter]]\npattern = \"ATT.tfs.*\"\nscale = 1.0\n"
        );
        let s = run(&study_file(dir.path(), name, &body), &dir.path().join(name), 2, false);
        assert_eq!(s.failed, 0);
        assert!(dir.path().join(name).join(file).is_file());
    }
}

#[test]
fn bad_study_files_name_their_field() {
    let dir = tempfile::tempdir().unwrap();
    let e = Study::from_file(study_file(dir.path(), "p", "method = \"sobol\"\noutputs = [\"sim2.plantarflexion_deg\"]\n[[parameter]]\npattern = \"XYZ.*\"\nscale = 1.0\n"), &Overrides::default()).unwrap_err();
    assert!(e.to_string().contains("XYZ.*") && e.to_string().contains("matches no parameter"), "{e}");
    let e = Study::from_file(study_file(dir.path(), "o", "method = \"sobol\"\noutputs = [\"sim9.plantarflexion_deg\"]\n[[parameter]]\npattern = \"ATT.A\"\nscale = 1.0\n"), &Overrides::default()).unwrap_err();
    assert!(e.to_string().contains("sim9"), "{e}");
}

#[test]
fn batch_keeps_going_past_a_bad_subject() {
    let dir = tempfile::tempdir().unwrap();
    let subjects = dir.path().join("subjects");
    std::fs::create_dir_all(&subjects).unwrap();
    let good = std::fs::read_to_string(root().join("atlas_geometry/borucka2019.toml")).unwrap();
    std::fs::write(subjects.join("s01.toml"), &good).unwrap();
    std::fs::write(subjects.join("s02.toml"), good.replace("tfs_radius = 23.05", "tfs_radius = 1.0")).unwrap();
    std::fs::write(subjects.join("s03.toml"), good.replace("tfs = [-3.90, 8.36, -25.0]", "tfs = [-3.90, 9.36, -25.0]"))
        .unwrap();
    let out = dir.path().join("batch");
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args([
            "batch",
            subjects.to_str().unwrap(),
            "--experiment",
            "experiments/study_base.toml",
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!o.status.success(), "one subject is bad");
    let mut r = csv::Reader::from_path(out.join("batch.csv")).unwrap();
    let rows: Vec<Vec<String>> = r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect();
    assert_eq!(
        rows.iter().map(|r| (r[0].as_str(), r[2].as_str())).collect::<Vec<_>>(),
        vec![("s01", "ok"), ("s02", "failed"), ("s03", "ok")]
    );
    assert!(rows[1][3].contains("tfs_radius"), "{}", rows[1][3]);
    assert!(out.join("s01/fitted.json").is_file() && out.join("s03/fitted.json").is_file());
    let header = r.headers().unwrap().clone();
    let col = header.iter().position(|h| h == "sim2.plantarflexion_deg").unwrap();
    assert!(rows[0][col].parse::<f64>().unwrap() > 20.0);
}

/// The y position of each text of an SVG, by its content.
fn svg_text_y(svg: &str) -> Vec<(String, f64)> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let y = t.split("y=\"").nth(1)?.split('"').next()?.parse().ok()?;
            let text = t.split('>').nth(1)?.split("</text").next()?.trim().to_string();
            Some((text, y))
        })
        .collect()
}

#[test]
fn the_tornado_puts_the_largest_effect_on_top() {
    let dir = tempfile::tempdir().unwrap();
    let body = "method = \"one-at-a-time\"\noutputs = [\"sim2.plantarflexion_deg\"]\n\
                [[parameter]]\npattern = \"*.tfs.*\"\nscale = 1.0\n";
    let s = run(&study_file(dir.path(), "tornado", body), &dir.path().join("out"), 2, false);
    let Analysis::OneAtATime { effects } = &s.analysis else { panic!() };
    let svg = std::fs::read_to_string(dir.path().join("out/figures/tornado_sim2_plantarflexion_deg.svg")).unwrap();
    let texts = svg_text_y(&svg);
    let y = |name: &str| {
        texts.iter().find(|(t, _)| t == name).map(|(_, y)| *y).unwrap_or_else(|| panic!("{name} not drawn"))
    };
    assert!(effects[0].swing >= effects[1].swing);
    assert!(
        y(&effects[0].parameter) < y(&effects[1].parameter),
        "{} must be above {}",
        effects[0].parameter,
        effects[1].parameter
    );
    assert!(y(&effects[1].parameter) < y(&effects[14].parameter));
}

#[test]
fn the_bundled_studies_run_with_few_failures() {
    let dir = tempfile::tempdir().unwrap();
    for (name, samples) in [("sensitivity_oat", None), ("monte_carlo", Some(60)), ("sobol", Some(6))] {
        let study = Study::from_file(
            root().join(format!("experiments/{name}.toml")),
            &Overrides { samples: samples.map_or(Samples::AsFiled, Samples::Count), seed: None },
        )
        .unwrap();
        let s = run_study(
            &study,
            &RunOptions { out: dir.path().join(name), threads: Some(2), resume: false, progress: None, cancel: None },
        )
        .unwrap()
        .summary;
        assert!(
            s.failed * 20 <= s.evaluated,
            "{name}: {} of {} samples failed: {:?}",
            s.failed,
            s.evaluated,
            s.failures.first()
        );
    }
}

/// A study whose experiment uses the law as printed (a jump to A/e at slack, so sim1's
/// 0.008 N·m has no equilibrium): every sample is `partial`, keeps the outputs that do not
/// depend on that step, and the analysis uses them.
#[test]
fn samples_with_failed_steps_keep_what_does_not_depend_on_them() {
    let dir = tempfile::tempdir().unwrap();
    let experiment_path = literal::literal_experiment(dir.path());
    let path = dir.path().join("partial.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"partial\"\nexperiment = {:?}\nmethod = \"monte-carlo\"\nsamples = 4\nseed = 3\nbootstrap = 50\n\
             outputs = [\"sim1.plantarflexion_deg\", \"sim1.peak_force_n.ATT\"]\n[[parameter]]\npattern = \"ATT.tcs.x\"\nscale = 0.01\n",
            experiment_path.to_str().unwrap()
        ),
    )
    .unwrap();
    let s = run(&path, &dir.path().join("out"), 1, false);
    assert_eq!((s.failed, s.partial), (0, 4), "{:?}", s.failures);
    assert!(s.failures[0].1.contains("sim1 at 0.008 N*m") && s.failures[0].1.contains("sim1.peak_force_n.ATT"));
    let Analysis::MonteCarlo { statistics } = &s.analysis else { panic!() };
    assert_eq!((statistics[0].n, statistics[1].n), (4, 0));
    let samples = std::fs::read_to_string(dir.path().join("out/samples.csv")).unwrap();
    assert_eq!(samples.lines().filter(|l| l.contains(",partial,")).count(), 4, "{samples}");
}

/// Sizes derived from a user's numbers are checked: a Sobol design of 1.5e18 samples, no
/// bootstrap resamples and a hundred thousand threads are errors naming the value.
#[test]
fn sizes_from_user_numbers_are_refused_with_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let sobol = "method = \"sobol\"\noutputs = [\"sim2.dorsiflexion_deg\"]\n[[parameter]]\npattern = \"*.tfs.*\"\nscale = 1.0\n";
    let path = study_file(dir.path(), "big", sobol);
    let e = Study::from_file(&path, &Overrides { samples: Samples::Count(1_537_228_672_809_129_302), seed: None })
        .unwrap_err();
    assert!(e.to_string().contains("`samples` = 1537228672809129302"), "{e}");
    let e = Study::from_file(study_file(dir.path(), "b0", &format!("bootstrap = 0\n{sobol}")), &Overrides::default())
        .unwrap_err();
    assert!(e.to_string().contains("`bootstrap` = 0"), "{e}");
    let study = Study::from_file(&path, &Overrides { samples: Samples::Count(2), seed: None }).unwrap();
    let opts =
        RunOptions { out: dir.path().join("out"), threads: Some(100_000), resume: false, progress: None, cancel: None };
    let e = run_study(&study, &opts).unwrap_err();
    assert!(e.to_string().contains("`threads` = 100000"), "{e}");
    assert!(!dir.path().join("out").exists(), "nothing written");
}

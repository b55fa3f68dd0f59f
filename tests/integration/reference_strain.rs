//! A ligament's reference strain ε₀ (its strain at the neutral pose, the atlas's
//! `reference_strain`): the 3D targets, the planar cables and the 3D-cable parent all see it
//! at neutral; studies and identify reach it as a named parameter; an OpenSim model carries it
//! as the slack length, both ways.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use talus::experiment::output::Output;
use talus::experiment::perturbed::perturbed_outputs;
use talus::experiment::Experiment;
use talus::geometry::atlas::Atlas;
use talus::geometry::parameter::ParameterPath;
use talus::geometry::pattern::expand;
use talus::identify::{identify, Identification};
use talus::model::law::Law;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::targets::target_point;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn literature() -> Atlas {
    Atlas::from_file(root().join("atlas_geometry/borucka2019.toml")).unwrap()
}

/// The literature atlas with ε₀ = 0.03·(k − 2.5) on ligament k: pre-tension and laxity.
fn strained() -> Atlas {
    let mut atlas = literature();
    for (k, l) in atlas.ligaments.iter_mut().enumerate() {
        l.reference_strain = 0.03 * (k as f64 - 2.5);
    }
    atlas
}

#[test]
fn the_strain_at_neutral_is_the_reference_strain_in_3d_in_the_plane_and_in_the_parent() {
    let atlas = strained();
    atlas.validate(Path::new("strained")).unwrap();
    let params: Vec<[f64; 2]> = atlas.ligaments.iter().map(|l| [l.a, l.b]).collect();
    let neutral = Vector3::zeros();
    let planar = PlanarModel::new(&atlas, Law::Funk, &params).unwrap().state(&neutral);
    let parent = PlanarModel::parent(&atlas, Law::Funk).unwrap().state(&neutral);
    for (k, l) in atlas.ligaments.iter().enumerate() {
        let e0 = l.reference_strain;
        let point = target_point(l, Law::Funk, &[0.0, 0.0, 0.0]);
        for (what, strain) in [
            ("3D target", point.strain_3d),
            ("planar target", point.strain_2d),
            ("planar cable", planar.cables[k].strain),
            ("parent cable", parent.cables[k].strain),
        ] {
            assert!((strain - e0).abs() <= 1e-15, "{} {what}: {strain} against {e0}", l.name);
        }
        // A pre-tensioned ligament pulls at neutral with the law's force at ε₀; a lax one not.
        let expected = if e0 > 0.0 { l.a * (l.b * e0).exp_m1() } else { 0.0 };
        assert!((point.force_3d - expected).abs() <= 1e-12 * expected.max(1.0), "{}", l.name);
    }
    // The literature atlas (ε₀ = 0) keeps its slack lengths exactly: the attachment distances.
    for l in &literature().ligaments {
        let d: f64 = (0..3).map(|i| (l.tcs[i] - l.tfs[i]).powi(2)).sum::<f64>().sqrt();
        assert_eq!(l.slack_length_3d(), d);
    }
}

#[test]
fn it_is_a_named_parameter_checked_in_range() {
    let atlas = literature();
    let paths = expand(&["*.reference_strain".into()], &atlas, Path::new("study.toml")).unwrap();
    assert_eq!(paths.len(), 6);
    let ptt: ParameterPath = "PTT.reference_strain".parse().unwrap();
    let mut moved = atlas.clone();
    ptt.set(&mut moved, 0.04, Path::new("x")).unwrap();
    assert_eq!(moved.ligaments[2].reference_strain, 0.04);
    assert_eq!(ptt.get(&moved, Path::new("x")).unwrap(), 0.04);
    let e = "medial.reference_strain".parse::<ParameterPath>().unwrap().get(&atlas, Path::new("x"));
    assert!(e.is_err());
    for bad in [0.51, -0.51, f64::NAN, f64::INFINITY] {
        let mut a = atlas.clone();
        a.ligaments[0].reference_strain = bad;
        let e = a.validate(Path::new("atlas.toml")).unwrap_err().to_string();
        assert!(e.contains("atlas.toml") && e.contains("reference_strain") && e.contains("ATT"), "{bad}: {e}");
    }
    // Written only where it is not zero: atlases without it stay byte-identical.
    assert!(!atlas.to_toml_string().contains("reference_strain"));
    assert!(moved.to_toml_string().contains("reference_strain = 0.04"));
    let text = moved.to_toml_string();
    let back: Atlas = toml::from_str(&text).unwrap();
    assert_eq!(back, moved);
}

#[test]
fn identify_recovers_a_pre_tension_from_the_outcomes_it_explains() {
    let experiment = Experiment::from_file(root().join("experiments/study_base.toml")).unwrap();
    let names = ["sim2.dorsiflexion_deg", "sim2.peak_force_dorsi_n.PTT"];
    let outputs: Vec<Output> = names.iter().map(|o| o.parse().unwrap()).collect();
    let truth = perturbed_outputs(
        &experiment,
        &["PTT.reference_strain".parse().unwrap()],
        &[0.02],
        &outputs,
        &EquilibriumSolver::new(),
    )
    .unwrap()
    .complete()
    .unwrap();
    let at_zero =
        perturbed_outputs(&experiment, &[], &[], &outputs, &EquilibriumSolver::new()).unwrap().complete().unwrap();
    assert!((truth[0] - at_zero[0]).abs() > 0.1, "2 % pre-tension of PTT moves dorsiflexion: {truth:?} {at_zero:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("id.toml");
    let mut body = format!(
        "name = \"pretension\"\nexperiment = {:?}\n[[parameter]]\npattern = \"PTT.reference_strain\"\nbound = 0.05\n",
        root().join("experiments/study_base.toml").to_str().unwrap()
    );
    for (n, v) in names.iter().zip(&truth) {
        body.push_str(&format!("[[target]]\noutput = \"{n}\"\nvalue = {v}\n"));
    }
    std::fs::write(&path, body).unwrap();
    let (report, atlas) = identify(&Identification::from_file(&path).unwrap()).unwrap();
    assert!(report.termination.converged, "{:?}", report.termination);
    let shift = report.parameters[0].shift;
    assert!((shift - 0.02).abs() < 1e-5, "identified {shift}");
    assert!((atlas.ligaments[2].reference_strain - 0.02).abs() < 1e-5);
}

#[test]
fn an_opensim_model_carries_it_as_the_slack_length_both_ways() {
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("strained.toml");
    std::fs::write(&source, strained().to_toml_string()).unwrap();
    let run = |args: &[&Path]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_talus")).args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let (fitted, model, back) = (dir.path().join("f.json"), dir.path().join("f.osim"), dir.path().join("back.toml"));
    run(&[Path::new("calibrate"), &source, Path::new("--out"), &fitted]);
    run(&[Path::new("export-osim"), &fitted, Path::new("--out"), &model]);
    let notes = run(&[Path::new("import-osim"), &dir.path().join("f_3d.osim"), Path::new("--out"), &back]);
    let read = Atlas::from_file(&back).unwrap();
    for (l, r) in strained().ligaments.iter().zip(&read.ligaments) {
        assert!(
            (l.reference_strain - r.reference_strain).abs() < 1e-12,
            "{}: {} {}",
            l.name,
            r.reference_strain,
            notes
        );
        assert!(notes.contains(&format!("{}: the element's slack length", l.name)), "{notes}");
    }
}

//! Outputs at a point of a sweep (`SIM.force_n_at.M.LIG`, `SIM.strain_at.M.LIG`,
//! `SIM.contact_force_n_at.M`, `SIM.theta_deg_at.M`, `SIM.moment_nm_at.DEG`): the value of the
//! model's own state at a step, the linear interpolation of the two around a point between
//! steps, and errors at load time for what the experiment does not have.

use std::path::PathBuf;

use talus::experiment::output::Output;
use talus::experiment::perturbed::perturbed_outputs;
use talus::experiment::{run_experiment, Experiment};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::paper_angle_deg;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The outputs of an unperturbed run, as a study sample reads them.
fn values(experiment: &Experiment, outputs: &[&str]) -> Vec<f64> {
    let outputs: Vec<Output> = outputs.iter().map(|o| o.parse().unwrap()).collect();
    for o in &outputs {
        o.check(experiment).unwrap();
    }
    perturbed_outputs(experiment, &[], &[], &outputs, &EquilibriumSolver::new()).unwrap().values
}

#[test]
fn values_at_a_moment_are_the_states_at_its_step_or_between_two() {
    let experiment = Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    let result = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let sim2 = result.simulations.iter().find(|s| s.spec.name == "sim2").unwrap();
    let step = |m: f64| sim2.sweep.points.iter().find(|p| (p.m_ext_nm - m).abs() < 1e-12).unwrap();
    let att = sim2.model.cables.iter().position(|c| c.name == "ATT").unwrap();
    let ptt = sim2.model.cables.iter().position(|c| c.name == "PTT").unwrap();
    // At the step of 4.8 N*m, and half-way between 0 and 0.2 N*m.
    let (at, lo, hi) = (step(4.8), step(0.0), step(0.2));
    let (s, l, h) = (sim2.model.state(&at.q), sim2.model.state(&lo.q), sim2.model.state(&hi.q));
    let mid = |a: f64, b: f64| a + (b - a) * 0.5;
    let expected = [
        s.cables[att].force,
        s.cables[att].strain,
        s.contact_force(),
        paper_angle_deg(at.q[0]),
        mid(l.cables[ptt].force, h.cables[ptt].force),
        mid(l.contact_force(), h.contact_force()),
        mid(paper_angle_deg(lo.q[0]), paper_angle_deg(hi.q[0])),
        4.8,
    ];
    let got = values(
        &experiment,
        &[
            "sim2.force_n_at.4.8.ATT",
            "sim2.strain_at.4.8.ATT",
            "sim2.contact_force_n_at.4.8",
            "sim2.theta_deg_at.4.8",
            "sim2.force_n_at.0.1.PTT",
            "sim2.contact_force_n_at.0.1",
            "sim2.theta_deg_at.0.1",
            &format!("sim2.moment_nm_at.{}", paper_angle_deg(at.q[0])),
        ],
    );
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        assert!((g - e).abs() <= 1e-9 * e.abs().max(1.0), "output {i}: {g} vs {e}");
    }
    assert!(expected[0] > 0.0 && expected[2] > 0.0, "ATT is taut and the joint in contact in plantarflexion");
}

#[test]
fn under_angle_control_the_moment_at_a_prescribed_angle_is_its_reaction() {
    let experiment = Experiment::from_file(root().join("experiments/angle_sim2.toml")).unwrap();
    let result = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let points = &result.simulations[0].sweep.points;
    let p10 = points.iter().find(|p| p.prescribed == 10.0).unwrap();
    let p11 = points.iter().find(|p| p.prescribed == 11.0).unwrap();
    let got = values(&experiment, &["sim2_angle.moment_nm_at.10", "sim2_angle.moment_nm_at.10.5"]);
    assert_eq!(got[0], p10.m_ext_nm);
    assert!((got[1] - 0.5 * (p10.m_ext_nm + p11.m_ext_nm)).abs() < 1e-12, "{got:?}");
}

#[test]
fn what_the_experiment_lacks_is_an_error_at_load_time() {
    let experiment = Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    let angle = Experiment::from_file(root().join("experiments/angle_sim2.toml")).unwrap();
    for (output, on, says) in [
        ("sim2.force_n_at.2.XYZ", &experiment, "no ligament `XYZ`"),
        ("sim9.strain_at.2.ATT", &experiment, "no simulation `sim9`"),
        ("sim1.contact_force_n_at.0.5", &experiment, "outside the range of `sim1`, -0.2 to 0.2 N·m"),
        ("sim2.theta_deg_at.-5.5", &experiment, "outside the range"),
        ("sim2_angle.moment_nm_at.40", &angle, "outside the range of `sim2_angle`, -24 to 31 deg"),
    ] {
        let e = output.parse::<Output>().unwrap().check(on).unwrap_err();
        assert!(e.contains(says), "{output}: {e}");
    }
    for bad in ["sim2.force_n_at.PTT", "sim2.force_n_at.x.PTT", "sim2.moment_nm_at.inf", "sim2.strain_at"] {
        assert!(bad.parse::<Output>().is_err(), "{bad}");
    }
}

#[test]
fn every_output_prints_as_it_parses() {
    for text in [
        "sim2.force_n_at.-2.5.PTT",
        "sim2.strain_at.0.1.ATF",
        "sim2.contact_force_n_at.5",
        "sim2.theta_deg_at.0.004",
        "sim2_angle.moment_nm_at.-12.5",
        "sim1.peak_force_dorsi_n.CF",
        "frontal_angle.PTF",
        "sim2.length_change_plantar.CF",
        "sim3.length_change_dorsi.PTT",
        "fit.TC.B",
    ] {
        assert_eq!(text.parse::<Output>().unwrap().to_string(), text);
    }
}

/// `fit.LIG.A` reads the unmodified atlas's calibration wherever its simulation stands in the
/// file (it read the first simulation's, a modified atlas's when that one came first).
#[test]
fn fit_outputs_read_the_base_calibration_whatever_the_simulation_order() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("experiments/paper.toml")).unwrap();
    let sim3 = text.find("[[simulation]]\nname = \"sim3\"").unwrap();
    let first = text.find("[[simulation]]").unwrap();
    let reordered = format!("{}{}\n{}", &text[..first], &text[sim3..], &text[first..sim3])
        .replace("\"../atlas_geometry/", &format!("\"{}/atlas_geometry/", root().display()));
    let path = dir.path().join("reordered.toml");
    std::fs::write(&path, reordered).unwrap();
    let reordered = Experiment::from_file(&path).unwrap();
    assert_eq!(reordered.file.simulations[0].name, "sim3");
    let paper = Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    let (a, b) = (values(&reordered, &["fit.PTT.A", "fit.PTT.B"]), values(&paper, &["fit.PTT.A", "fit.PTT.B"]));
    assert_eq!(a, b);
    let sim3_fit = run_experiment(&reordered, &EquilibriumSolver::new()).unwrap().calibrations[0]
        .calibration
        .fits
        .iter()
        .find(|f| f.name == "PTT")
        .unwrap()
        .a;
    assert_ne!(a[0], sim3_fit, "sim3's own (modified) calibration differs");
    // With every simulation modifying the atlas there is no base fit to read.
    let only_sim3 = text[..first].to_string() + &text[sim3..];
    let path = dir.path().join("only_sim3.toml");
    std::fs::write(
        &path,
        only_sim3.replace("\"../atlas_geometry/", &format!("\"{}/atlas_geometry/", root().display())),
    )
    .unwrap();
    let e = "fit.PTT.A".parse::<Output>().unwrap().check(&Experiment::from_file(&path).unwrap()).unwrap_err();
    assert!(e.contains("no base calibration"), "{e}");
}

/// A spatial case's outputs read its CSV's rows: at a step, the row; between two, their
/// interpolation; a value read at (or next to) an unstable equilibrium, and a peak over a sweep
/// that holds one, are refused with the step named, and the rest of the sample is kept.
#[test]
fn spatial_outputs_read_their_rows_and_refuse_unstable_equilibria() {
    let experiment = Experiment::from_file(root().join("tests/data/unstable_inversion.toml")).unwrap();
    let result = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let case = &result.spatial[0];
    let row = |m: f64| case.sweep.points.iter().position(|p| p.prescribed == m).unwrap();
    let angles = |k: usize| talus::spatial::pose::anatomical_deg(&case.sweep.points[k].pose().unwrap(), false);
    let outputs = [
        "spatial.inversion_ATF.inversion_deg_at.2",
        "spatial.inversion_ATF.plantarflexion_deg_at.-2.25",
        "spatial.inversion_ATF.inversion_deg_at.4.75",
        "spatial.inversion_ATF.peak_force_n.CF",
        "spatial.inversion_ATF.force_n_at.-3.CF",
    ];
    let parsed: Vec<Output> = outputs.iter().map(|o| o.parse().unwrap()).collect();
    let got = perturbed_outputs(&experiment, &[], &[], &parsed, &EquilibriumSolver::new()).unwrap();
    assert_eq!(got.values[0], angles(row(2.0))[1]);
    let (a, b) = (angles(row(-2.5))[0], angles(row(-2.0))[0]);
    assert!((got.values[1] - (a + (b - a) * 0.5)).abs() < 1e-12, "{got:?}");
    assert!(got.values[2].is_nan() && got.values[3].is_nan(), "{got:?}");
    let why = got.incomplete.unwrap();
    assert!(why.contains("inversion_deg_at.4.75") && why.contains("4.5 is unstable"), "{why}");
    assert!(why.contains("peak_force_n.CF") && why.contains("is unstable"), "{why}");
    assert!(got.values[4].is_finite());
    // A cut ligament, an unknown case and a family of the other model are refused at load time.
    for (output, says) in [
        ("spatial.inversion_ATF.force_n_at.2.ATF", "`ATF` is cut"),
        ("spatial.inversion_X.inversion_deg_at.2", "no spatial case `inversion_X`"),
        ("spatial.inversion_ATF.inversion_deg_at.7", "outside the range"),
        ("spatial.inversion_ATF.contact_force_n_at.2.middle", "no contact pair `middle`"),
    ] {
        let e = output.parse::<Output>().unwrap().check(&experiment).unwrap_err();
        assert!(e.contains(says), "{output}: {e}");
    }
}

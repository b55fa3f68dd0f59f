//! The statics end to end: snap-through of a constructed geometry, angle against moment
//! control, angle-controlled experiments and `talus sweep --angle`, and what a batch or a
//! study keeps when load steps are not accepted.

// Shared with the campaign, which uses all of it.
use crate::support::literal;
use crate::support::reduced_scan;

use literal::literal_experiment;

use std::path::PathBuf;
use std::process::Command;

use nalgebra::Vector2;
use talus::experiment::{run_experiment, Experiment};
use talus::model::{cable::Cable, contact::Contact, law::Law};
use talus::statics::equilibrium::{EquilibriumSolver, FailureReason, Method};
use talus::statics::model::{residual_l1, PlanarLoad, PlanarModel};
use talus::statics::sweep::{angle_sweep, sweep, AngleSweepSpec, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A ball in a socket at the origin (0.01 mm of play) and two cables: OVER, whose line passes
/// over the rolling centre as the TCS turns toward θ > 0 (its moment arm shrinks to zero at
/// 20° and turns round), and SIDE, softer, with a lever arm that keeps growing.
fn snap_model() -> PlanarModel {
    let d = 20f64.to_radians();
    PlanarModel {
        cables: vec![
            Cable::new(
                "OVER",
                Vector2::new(0.0, 30.0),
                Vector2::new(-20.0 * d.sin(), -20.0 * d.cos()),
                Law::Funk,
                [1.0, 100.0],
            )
            .unwrap(),
            Cable::new("SIDE", Vector2::new(-30.0, 0.0), Vector2::new(-20.0, 5.0), Law::Funk, [0.5, 20.0]).unwrap(),
        ],
        contacts: vec![Contact::new("ball", Vector2::zeros(), Vector2::zeros(), 20.0, 19.99, 10.0, 0.46).unwrap()],
    }
}

#[test]
fn a_cable_over_the_rolling_centre_snaps_through_and_is_reported() {
    let model = snap_model();
    let s = sweep(&model, &SweepSpec { from_nm: -0.01, to_nm: 0.01, steps: 41 }, &EquilibriumSolver::new())
        .expect("a valid sweep");
    assert!(s.points.iter().all(|p| p.accepted), "{:?}", s.failed_loads());
    assert_eq!(s.snaps.len(), 1, "{:?}", s.snaps);
    let snap = s.snaps[0];
    assert_eq!((snap.from_nm, snap.to_nm), (-0.0035, -0.004));
    assert!(snap.from_deg > -8.0 && snap.from_deg < -6.0 && snap.to_deg < -29.0 && snap.to_deg > -31.0, "{snap:?}");
    // The independent scan: the hump's extreme lies between the two loads, and at −0.004 N·m the
    // only equilibria within the hump's reach are the far branch's.
    let scan = reduced_scan::ReducedScan::of(&model);
    let hump = scan
        .theta
        .iter()
        .zip(&scan.moment_nm)
        .filter(|(t, _)| **t > 0.0 && **t < 20f64.to_radians())
        .map(|(_, m)| *m)
        .fold(f64::INFINITY, f64::min);
    assert!(hump < -0.0035 && hump > -0.004, "the hump's extreme {hump} N*m");
    let (lo, hi) = scan.first_root_from(-snap.from_deg.to_radians(), snap.from_nm, snap.to_nm).unwrap();
    let theta = -snap.to_deg.to_radians();
    assert!(theta >= lo - reduced_scan::STEP_RAD && theta <= hi + reduced_scan::STEP_RAD);
    // The census names the loads where the fold leaves three equilibria (the followed one, the
    // unstable one and the far branch's) and no others.
    let mut counted = s.clone();
    talus::statics::sweep::Census::of(&model, &PlanarLoad::default(), 90.0).unwrap().count(&mut counted);
    let count = |m: f64| counted.points.iter().find(|p| p.prescribed == m).unwrap().equilibria.unwrap();
    assert_eq!((count(-0.002), count(-0.0035), count(-0.0045), count(0.005)), (3, 3, 1, 1));
    // Every equilibrium the sweep followed is stable; under angle control the fold's unstable
    // stretch (dM/dθ < 0 between about −10° and −28°) is held and reported unstable.
    assert!(s.points.iter().filter(|p| p.m_ext_nm != 0.0).all(|p| p.stability().unwrap().stable()));
    let a = angle_sweep(&model, &AngleSweepSpec { from_deg: -35.0, to_deg: 0.0, steps: 36 }, &EquilibriumSolver::new())
        .expect("a valid sweep");
    let unstable: Vec<f64> =
        a.points.iter().filter(|p| p.stability().unwrap().min_eigenvalue < 0.0).map(|p| p.prescribed).collect();
    assert!(unstable.contains(&-20.0) && !unstable.contains(&-5.0) && !unstable.contains(&-33.0), "{unstable:?}");
}

#[test]
fn angle_control_holds_each_moment_controlled_equilibrium_with_its_moment() {
    let mut experiment = Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    // The atlas identified without a prior, whose sim2 reaches beyond ±4 N·m at its ends.
    experiment.atlas = talus::Atlas::from_file(root().join("atlas_geometry/borucka2019-identified.toml")).unwrap();
    let result = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let sim2 = &result.simulations[1];
    let angles: Vec<f64> = sim2.sweep.points.iter().map(|p| talus::statics::model::paper_angle_deg(p.q[0])).collect();
    for (p, deg) in sim2.sweep.points.iter().zip(&angles) {
        let b = talus::statics::angle::balance_at(
            &sim2.model,
            -deg.to_radians(),
            Vector2::zeros(),
            &PlanarLoad::default(),
            1e-11,
        )
        .unwrap();
        assert!(
            (b.reaction_moment_nm() - p.m_ext_nm).abs() <= 1e-9 * p.m_ext_nm.abs().max(1e-3),
            "{deg}: {} vs {}",
            b.reaction_moment_nm(),
            p.m_ext_nm
        );
        assert!(residual_l1(&sim2.model.residual(&b.q, &PlanarLoad::moment(b.reaction_moment_nm()))) < 1e-10);
    }
    // An angle sweep across the range: the reaction grows with the angle, stable throughout.
    let a = angle_sweep(
        &sim2.model,
        &AngleSweepSpec { from_deg: -23.0, to_deg: 30.0, steps: 54 },
        &EquilibriumSolver::new(),
    )
    .expect("a valid sweep");
    assert!(a.points.iter().all(|p| p.accepted && p.method == Method::Balance));
    assert!(a.points.windows(2).all(|w| w[1].m_ext_nm > w[0].m_ext_nm), "monotone moments");
    assert!(a.points[0].m_ext_nm < -4.0 && a.points[53].m_ext_nm > 4.0);
}

fn talus(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_talus")).args(args).current_dir(root()).output().expect("talus runs")
}

#[test]
fn angle_simulations_run_from_experiment_files_and_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("angle");
    let o = talus(&["run", "experiments/angle_sim2.toml", "--out", out.to_str().unwrap(), "--no-figures"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("sim2_angle.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows.len(), 56);
    assert_eq!((&rows[0][col("theta_deg")], &rows[55][col("theta_deg")]), ("-24", "31"));
    assert!(rows.iter().all(|x| &x[col("accepted")] == "true" && &x[col("method")] == "balance"));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["simulations"][0]["control"], "angle");
    assert_eq!(summary["simulations"][0]["from_deg"], -24.0);

    let fitted = out.join("fitted.json");
    let o = talus(&["sweep", fitted.to_str().unwrap(), "--angle", "--from", "-10", "--to", "10", "--steps", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().count(), 6, "{text}");
    assert!(text.lines().nth(3).unwrap().starts_with("0,0,0,0,0,true"), "{text}");

    // Each control takes only its own fields.
    for (bad, field) in [
        ("control = \"angle\"\nfrom_nm = -1.0\nto_nm = 1.0\nsteps = 5", "from_nm"),
        ("control = \"angle\"\nfrom_deg = -1.0\nsteps = 5", "to_deg"),
        ("from_deg = -1.0\nto_deg = 1.0\nsteps = 5", "from_deg"),
        ("control = \"angle\"\nfrom_deg = -190.0\nto_deg = 1.0\nsteps = 5", "from_deg"),
    ] {
        let text = format!(
            "name = \"x\"\natlas = \"{}\"\n[[simulation]]\nname = \"s\"\n{bad}\n",
            root().join("atlas_geometry/borucka2019.toml").display()
        );
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let e = Experiment::from_file(&path).unwrap_err().to_string();
        assert!(e.contains(&format!("`{field}`")) && e.contains("bad.toml"), "{e}");
    }
}

#[test]
fn failed_steps_say_why_and_leave_what_does_not_depend_on_them() {
    let dir = tempfile::tempdir().unwrap();
    let experiment = Experiment::from_file(literal_experiment(dir.path())).unwrap();
    let result = run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let failures = result.failures();
    assert_eq!(failures.len(), 2, "{failures:?}");
    assert!(failures.iter().all(|f| f.reason == FailureReason::Discontinuity));
    assert_eq!((failures[0].sweep.to_string(), failures[0].prescribed), ("sim1".to_string(), 0.008));
    let sim1 = &result.simulations[0].sweep;
    let failed = sim1.points.iter().find(|p| !p.accepted).unwrap();
    assert!(
        residual_l1(&result.simulations[0].model.residual(&failed.q, &PlanarLoad::moment(failed.m_ext_nm))) >= 1e-10
    );

    // A study sample keeps the outputs that do not depend on the failed steps.
    let outputs: Vec<talus::experiment::output::Output> = [
        "sim1.dorsiflexion_deg",
        "sim1.plantarflexion_deg",
        "sim1.peak_force_n.ATT",
        "sim2.peak_force_n.ATT",
        "sim1.theta_deg_at.0.004",
        "sim1.theta_deg_at.0.1",
        "fit.ATT.A",
    ]
    .iter()
    .map(|o| o.parse().unwrap())
    .collect();
    let e = talus::experiment::perturbed::perturbed_outputs(&experiment, &[], &[], &outputs, &EquilibriumSolver::new())
        .unwrap();
    let available: Vec<bool> = e.values.iter().map(|v| v.is_finite()).collect();
    assert_eq!(available, [true, true, false, true, false, true, true], "{:?}", e.values);
    let why = e.incomplete.unwrap();
    assert!(why.contains("sim1 at 0.008 N*m") && why.contains("sim1.peak_force_n.ATT"), "{why}");

    // A batch subject keeps its calibration, its sweeps and the values they support.
    let atlases = dir.path().join("atlases");
    std::fs::create_dir(&atlases).unwrap();
    std::fs::copy(root().join("atlas_geometry/borucka2019-identified.toml"), atlases.join("s1.toml")).unwrap();
    let out = dir.path().join("batch");
    let results = talus::studies::batch::run_batch(
        &talus::studies::batch::atlas_files(&atlases).unwrap(),
        Some(&experiment),
        &talus::io::progress::Silent,
        None,
    )
    .unwrap();
    talus::formats::batch::write_batch(&out, &results, Some(&experiment)).unwrap();
    assert!(results[0].outcome.is_ok());
    let mut r = csv::Reader::from_path(out.join("batch.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let row = r.records().next().unwrap().unwrap();
    let get = |name: &str| row[header.iter().position(|h| h == name).unwrap()].to_string();
    assert_eq!(get("status"), "partial");
    assert!(get("message").contains("sim1 at 0.008 N*m"), "{}", get("message"));
    assert!(!get("sim1.dorsiflexion_deg").is_empty() && get("sim1.peak_force_n.ATT").is_empty());
    assert!(!get("sim2.peak_force_n.ATT").is_empty() && !get("ATT.A").is_empty());
    for f in ["fitted.json", "sim1.csv", "sim2.csv", "sim3.csv"] {
        assert!(out.join("s1").join(f).is_file(), "{f}");
    }
}

#[test]
fn a_batch_subject_with_another_ligament_set_is_refused_not_reported_empty() {
    let dir = tempfile::tempdir().unwrap();
    let atlases = dir.path().join("atlases");
    std::fs::create_dir(&atlases).unwrap();
    let full = std::fs::read_to_string(root().join("atlas_geometry/borucka2019.toml")).unwrap();
    std::fs::write(atlases.join("a.toml"), &full).unwrap();
    // The same atlas without its last ligament (PTF).
    let cut = full.find("[[ligament]]\nname = \"PTF\"").expect("PTF entry");
    let rest = &full[cut..];
    let end = rest.find("[[contact]]").unwrap();
    std::fs::write(atlases.join("b.toml"), format!("{}{}", &full[..cut], &rest[end..])).unwrap();
    let out = dir.path().join("out");
    let files = talus::studies::batch::atlas_files(&atlases).unwrap();
    let results = talus::studies::batch::run_batch(&files, None, &talus::io::progress::Silent, None).unwrap();
    talus::formats::batch::write_batch(&out, &results, None).unwrap();
    let mut r = csv::Reader::from_path(out.join("batch.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!((&rows[0][2], &rows[1][2]), ("ok", "failed"));
    assert!(rows[1][3].contains("differs from the batch's"), "{}", &rows[1][3]);
}

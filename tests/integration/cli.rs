//! The `talus` binary end to end on the bundled atlas.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn talus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_talus")).args(args).current_dir(root()).output().expect("talus runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r.records().map(|row| row.unwrap().iter().map(String::from).collect()).collect();
    (header, rows)
}

#[test]
fn run_writes_every_output_and_prints_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let o = talus(&["run", "experiments/paper.toml", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    for needle in ["calibration base", "calibration sim3", "sim1", "sim2", "sim3", "51/51"] {
        assert!(stdout.contains(needle), "missing {needle:?} in\n{stdout}");
    }
    for f in [
        "targets.csv",
        "fitted.json",
        "fitted.csv",
        "sim1.csv",
        "sim2.csv",
        "sim3.csv",
        "sim3_fitted.json",
        "summary.json",
        "fitted.osim",
        "fitted_3d.osim",
        "sim3_fitted.osim",
        "sim3_fitted_3d.osim",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let (header, rows) = read_csv(&out.join("sim2.csv"));
    assert_eq!(&header[..6], ["m_ext_nm", "theta_deg", "px_mm", "py_mm", "residual", "accepted"]);
    for h in ["strain_ATT", "force_PTT_n", "contact_force_n", "penetration_medial_mm", "penetration_lateral_mm"] {
        assert!(header.iter().any(|x| x == h), "column {h}");
    }
    assert_eq!(rows.len(), 51);
    assert!(rows.iter().all(|r| r[5] == "true"));
    assert_eq!((rows[0][0].as_str(), rows[25][0].as_str(), rows[50][0].as_str()), ("-5", "0", "5"));
    // Dorsiflexion at −5 N·m is negative in the paper's sense, plantarflexion at +5 positive.
    let theta = |r: &Vec<String>| r[1].parse::<f64>().unwrap();
    assert!(theta(&rows[0]) < -10.0 && theta(&rows[50]) > 10.0);

    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let sims = summary["simulations"].as_array().unwrap();
    assert_eq!(sims.len(), 3);
    for s in sims {
        assert_eq!(s["accepted_steps"], 51);
        assert!(s["dorsiflexion_deg"].as_f64().unwrap() > 0.0 && s["plantarflexion_deg"].as_f64().unwrap() > 0.0);
        assert!(s["ligaments"]
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l["name"] == "TC" && l["mean_abs_strain"].as_f64().unwrap() > 0.0));
    }
    let s2 = &sims[1];
    let d = s2["dorsiflexion_deg"].as_f64().unwrap();
    let (_, rows) = read_csv(&out.join("sim2.csv"));
    assert_eq!(d, -rows[0][1].parse::<f64>().unwrap());
}

#[test]
fn calibrate_without_projection_reaches_the_same_minima_by_another_path() {
    let dir = tempfile::tempdir().unwrap();
    let fits = |name: &str, extra: &[&str]| {
        let fitted = dir.path().join(name).join("fitted.json");
        let mut args = vec!["calibrate", "atlas_geometry/borucka2019.toml", "--out", fitted.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = talus(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        read_csv(&dir.path().join(name).join("fitted.csv"))
    };
    let ((header, projected), (_, full)) = (fits("projected", &[]), fits("full", &["--no-projection"]));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut paths_differ = false;
    for (p, f) in projected.iter().zip(&full) {
        for name in ["A_n", "B"] {
            let (x, y): (f64, f64) = (p[col(name)].parse().unwrap(), f[col(name)].parse().unwrap());
            assert!((x - y).abs() <= 1e-9 * y.abs(), "{}: {name} {x} vs {y}", p[0]);
        }
        paths_differ |= p[col("evaluations")] != f[col("evaluations")];
    }
    assert!(paths_differ);
}

#[test]
fn calibrate_then_sweep_reloads_the_fitted_model() {
    let dir = tempfile::tempdir().unwrap();
    let fitted = dir.path().join("fitted.json");
    let o = talus(&["calibrate", "atlas_geometry/borucka2019.toml", "--out", fitted.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("exactly determined"));
    assert!(dir.path().join("fitted_targets.csv").is_file() && dir.path().join("fitted.csv").is_file());
    let o = talus(&["sweep", fitted.to_str().unwrap(), "--from", "-5", "--to", "5", "--steps", "11"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 12);
    assert!(lines[0].starts_with("m_ext_nm,theta_deg"));
    // The fitted.json of a run sweeps to the run's own angles at the same loads.
    let run_dir = dir.path().join("run");
    assert!(talus(&["run", "experiments/paper.toml", "--out", run_dir.to_str().unwrap()]).status.success());
    let o =
        talus(&["sweep", run_dir.join("fitted.json").to_str().unwrap(), "--from", "-5", "--to", "5", "--steps", "11"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let swept = text(&o.stdout);
    let last: Vec<&str> = swept.lines().nth(11).unwrap().split(',').collect();
    let (_, sim2) = read_csv(&run_dir.join("sim2.csv"));
    let a: f64 = last[1].parse().unwrap();
    let b: f64 = sim2[50][1].parse().unwrap();
    assert!((a - b).abs() < 1e-9 * b.abs(), "{a} vs {b}");
}

#[test]
fn a_failed_load_step_exits_non_zero_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let fitted = dir.path().join("fitted.json");
    assert!(talus(&["calibrate", "atlas_geometry/borucka2019.toml", "--out", fitted.to_str().unwrap()])
        .status
        .success());
    let csv = dir.path().join("s.csv");
    let o = talus(&[
        "sweep",
        fitted.to_str().unwrap(),
        "--from",
        "-1000",
        "--to",
        "1000",
        "--steps",
        "3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("not accepted"), "{}", text(&o.stderr));
    let (_, rows) = read_csv(&csv);
    assert_eq!(rows[0][5], "false");
    assert_eq!(rows[0][1], "NaN");
    assert_eq!(rows[1][5], "true");
}

#[test]
fn bad_inputs_give_errors_that_name_the_file() {
    let o = talus(&["run", "experiments/missing.toml"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("experiments/missing.toml"), "{}", text(&o.stderr));
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"schema_version\": 1}").unwrap();
    let o = talus(&["sweep", bad.to_str().unwrap(), "--from", "-1", "--to", "1"]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(err.contains("bad.json") && err.contains("missing field"), "{err}");
    let o = talus(&["sweep", bad.to_str().unwrap(), "--from", "1", "--to", "-1"]);
    assert!(text(&o.stderr).contains("to_nm"), "{}", text(&o.stderr));
}

#[test]
fn help_explains_units_and_signs() {
    let o = talus(&["--help"]);
    let help = text(&o.stdout);
    assert!(help.contains("N*m") && help.contains("dorsiflexion"), "{help}");
    for sub in ["run", "calibrate", "sweep"] {
        let o = talus(&[sub, "--help"]);
        assert!(o.status.success() && text(&o.stdout).contains("Usage"), "{sub}");
    }
}

#[test]
fn fit_law_reports_a_users_tensile_test() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("specimen.csv");
    let mut csv = String::from("# strain, force [N]\nstrain,force_n\n");
    for i in 1..=10 {
        let e = 0.01 * i as f64;
        let noise = 0.02 * ((i * 7) % 5) as f64 - 0.04;
        csv.push_str(&format!("{e},{}\n", 1.5 * ((25.0 * e).exp() - 1.0) + noise));
    }
    std::fs::write(&data, csv).unwrap();
    let json = dir.path().join("report.json");
    let o = talus(&["fit-law", data.to_str().unwrap(), "--out", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text_of(&o));
    let out = text(&o.stdout);
    assert!(out.contains("±") && out.contains("R^2") && out.contains("determined"), "{out}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let a = report["fit"]["A_n"].as_f64().unwrap();
    assert!((a - 1.5).abs() < 0.1, "{a}");
    assert!(report["fit"]["corr_AB"].as_f64().unwrap() < -0.9);
    for solver in ["gauss-newton", "trust-region", "nelder-mead"] {
        let o = talus(&["fit-law", data.to_str().unwrap(), "--solver", solver]);
        assert!(o.status.success(), "{solver}: {}", text_of(&o));
    }
    std::fs::write(&data, "strain,force_n\n0.01,1\n0.02,oops\n").unwrap();
    let o = talus(&["fit-law", data.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o.stderr).contains("line 3"), "{}", text_of(&o));
}

fn text_of(o: &Output) -> String {
    format!("{}{}", text(&o.stdout), text(&o.stderr))
}

#[test]
fn run_without_figures_writes_the_numbers_only() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let o = talus(&["run", "experiments/paper.toml", "--out", out.to_str().unwrap(), "--no-figures"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(out.join("summary.json").is_file() && out.join("sim2.csv").is_file());
    assert!(!out.join("figures").exists() && !out.join("report.md").exists());
    assert!(talus(&["plot", out.to_str().unwrap()]).status.success());
    assert!(out.join("figures/theta_sim2.png").is_file() && out.join("report.md").is_file());
}

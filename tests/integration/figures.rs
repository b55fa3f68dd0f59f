//! Figures and report: a file for each simulation, SVGs with the expected series, PNGs that
//! decode at their size, and a fresh run that reproduces the committed results/paper numbers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::svg;
use svg::{Sample, Svg};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_paper(out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["run", "experiments/paper.toml", "--out", out.to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(buf.iter().any(|&b| b != 255), "{} is blank", path.display());
    (info.width, info.height)
}

#[test]
fn every_figure_is_written_readable_and_has_its_series() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    let fig = out.join("figures");
    for sim in ["sim1", "sim2", "sim3"] {
        for kind in ["theta", "strain", "force"] {
            for ext in ["svg", "png"] {
                assert!(fig.join(format!("{kind}_{sim}.{ext}")).is_file(), "{kind}_{sim}.{ext}");
            }
        }
    }
    for extra in ["theta_sim2_sim3", "model_sim2", "model_sim3", "fig3_PTT", "fig3_ATT"] {
        assert!(fig.join(format!("{extra}.svg")).is_file() && fig.join(format!("{extra}.png")).is_file(), "{extra}");
    }
    let svg = std::fs::read_to_string(fig.join("force_sim2.svg")).unwrap();
    for label in ["ATT", "TC", "PTT", "ATF", "CF", "PTF", "contact", "Mₑₓₜ [N·m]", "force [N]"] {
        assert!(svg.contains(label), "force_sim2.svg lacks {label:?}");
    }
    assert!(svg.matches("<polyline").count() >= 7, "one polyline per series");
    assert_eq!(png_size(&fig.join("force_sim2.png")), (1000, 640));
    assert_eq!(png_size(&fig.join("fig3_PTT.png")), (1120, 860));
    assert_eq!(png_size(&fig.join("model_sim2.png")), (1440, 542));
    let model = std::fs::read_to_string(fig.join("model_sim2.svg")).unwrap();
    for key in
        ["TFS (tibia–fibula, fixed)", "TCS (talus–calcaneus)", "tibial, female", "talar, male", "thick where taut"]
    {
        assert!(model.contains(key), "model_sim2.svg does not say {key:?}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| #2 PTT peak force, dorsiflexion [N] | 370.93 |"), "{report}");
    assert!(report.contains("![force_sim2](figures/force_sim2.png)"));
    // A row that is no number says why, from the data; the atlas's provenance is its own.
    assert!(
        report.contains("| #3 drop of the plantarflexion contact force from #2 [N] (a) | ≈ 100 | none | — |"),
        "{report}"
    );
    assert!(report.contains("(a) In #3, PTT is slack at every plantarflexion load"), "{report}");
    // Read off the experiment's own atlas, so that promoting another default breaks nothing here.
    let atlas = talus::Experiment::from_file(root().join("experiments/paper.toml")).unwrap().atlas;
    assert!(report.contains(&format!("This run's atlas is `{}`: Identified by", atlas.meta.name)), "{report}");
    assert!(!report.contains("until the atlas is identified"), "{report}");
    let ptf = &atlas.ligaments[atlas.ligament_index("PTF").unwrap()];
    let line = format!("- PTF: {:.2} mm on the plane of {:.2} mm in 3D;", ptf.slack_length_2d(), ptf.slack_length_3d());
    assert!(report.contains(&line), "{line}\n{report}");
}

#[test]
fn plot_redraws_without_recomputing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    std::fs::remove_dir_all(out.join("figures")).unwrap();
    std::fs::remove_file(out.join("report.md")).unwrap();
    let before = std::fs::read(out.join("sim2.csv")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_talus")).args(["plot", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("figures/theta_sim1.png").is_file() && out.join("report.md").is_file());
    assert_eq!(before, std::fs::read(out.join("sim2.csv")).unwrap());
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["plot", dir.path().join("nothing").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("has no manifest.json"));
}

/// Every number of every committed CSV, compared with a fresh run to 1e-9 relative (absolute
/// below 1: the residual loads, ~1e-11, are rounding noise).
#[test]
fn a_fresh_run_reproduces_the_committed_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    let committed = root().join("results/paper");
    let mut compared = 0;
    for entry in std::fs::read_dir(&committed).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("csv") {
            continue;
        }
        let name = path.file_name().unwrap();
        let read = |p: &Path| -> Vec<Vec<String>> {
            let mut r = csv::Reader::from_path(p).unwrap();
            r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect()
        };
        let (old, new) = (read(&path), read(&out.join(name)));
        assert_eq!(old.len(), new.len(), "{name:?}");
        for (a, b) in old.iter().zip(&new) {
            for (x, y) in a.iter().zip(b) {
                match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(u), Ok(v)) if u.is_finite() => {
                        assert!((u - v).abs() <= 1e-9 * u.abs().max(v.abs()).max(1.0), "{name:?}: {u} vs {v}");
                        compared += 1;
                    }
                    _ => assert_eq!(x, y, "{name:?}"),
                }
            }
        }
    }
    assert!(compared > 3000, "compared only {compared} numbers");
}

fn svgs(dir: &Path) -> Vec<(String, Svg)> {
    let mut out: Vec<(String, Svg)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("svg"))
        .map(|p| {
            (p.file_name().unwrap().to_string_lossy().into_owned(), Svg::parse(&std::fs::read_to_string(&p).unwrap()))
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Every figure of the paper's run and of a one-at-a-time and a Monte Carlo study, read back
/// from its SVG: no text outside the canvas or on another text, no line outside the canvas,
/// every legend entry drawn unlike the others of its legend, and a series drawn alike in every
/// figure it appears in.
#[test]
fn figures_keep_their_text_inside_and_their_series_apart() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    let mut figures = svgs(&out.join("figures"));
    for (study, samples) in [("sensitivity_oat.toml", None), ("monte_carlo.toml", Some("60"))] {
        let folder = dir.path().join(study);
        let mut args = vec!["study", study, "--out", folder.to_str().unwrap(), "--threads", "2"];
        if let Some(n) = samples {
            args.extend(["--samples", n]);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_talus"))
            .args(&args)
            .current_dir(root().join("experiments"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{study}: {}", String::from_utf8_lossy(&o.stderr));
        let found = svgs(&folder.join("figures"));
        assert!(!found.is_empty(), "{study} drew no figure");
        figures.extend(found);
    }
    assert!(figures.len() >= 20, "{} figures", figures.len());
    let mut styles: BTreeMap<String, (String, (String, bool))> = BTreeMap::new();
    let mut entries = 0;
    for (name, fig) in &figures {
        let outside = fig.texts_outside();
        assert!(outside.is_empty(), "{name}: text outside the {}x{} canvas: {outside:#?}", fig.width, fig.height);
        let overlaps = fig.overlapping_texts();
        assert!(overlaps.is_empty(), "{name}: texts overlap: {overlaps:#?}");
        let off = fig.points.iter().filter(|&&(x, y)| x < 0.0 || y < 0.0 || x > fig.width || y > fig.height).count();
        assert_eq!(off, 0, "{name}: {off} line points outside the canvas");
        for legend in &fig.legends {
            let mut seen: Vec<&Sample> = Vec::new();
            for (label, sample) in legend {
                assert!(!sample.color.is_empty(), "{name}: {label:?} has no visible sample");
                assert!(!seen.contains(&sample), "{name}: {label:?} is drawn like another entry: {sample:?}");
                seen.push(sample);
                entries += 1;
                // The same series (by its label) keeps its colour and dash across figures.
                let key = (sample.color.clone(), sample.dashed);
                if let Some((first, style)) = styles.get(label) {
                    assert_eq!(style, &key, "{label:?} is drawn one way in {first} and another in {name}");
                } else {
                    styles.insert(label.clone(), (name.clone(), key));
                }
            }
        }
    }
    assert!(entries > 100, "only {entries} legend entries read");
    // The 3D target is a dot in its legend, and the literature curve a dashed line.
    let fig3 = &figures.iter().find(|(n, _)| n == "fig3_ATT.svg").unwrap().1;
    let legend: BTreeMap<_, _> = fig3.legends[0].iter().cloned().collect();
    let target = legend.iter().find(|(l, _)| l.starts_with("target")).unwrap().1;
    assert!(target.dot && !target.line, "{target:?}");
    let literature = legend.iter().find(|(l, _)| l.starts_with("planar, literature")).unwrap().1;
    assert!(literature.dashed, "{literature:?}");
}

/// The y-axis of each panel of Fig. 3 is set by the data (the 3D target and the fitted cable
/// at it, both recomputed here from targets.csv and fitted.csv), not by the literature cable,
/// which reaches 1e14 N for ATF; a slack panel says so.
#[test]
fn fig3_axes_hold_the_data_not_the_literature_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    let rows = |name: &str| -> Vec<BTreeMap<String, String>> {
        let mut r = csv::Reader::from_path(out.join(name)).unwrap();
        let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        r.records().map(|x| h.iter().cloned().zip(x.unwrap().iter().map(String::from)).collect()).collect()
    };
    let fits = rows("fitted.csv");
    let targets = rows("targets.csv");
    let f = |r: &BTreeMap<String, String>, k: &str| r[k].parse::<f64>().unwrap();
    let mut slack_panels = 0;
    for fit in &fits {
        let name = &fit["ligament"];
        let (a, b) = (f(fit, "A_n"), f(fit, "B"));
        let svg = Svg::parse(&std::fs::read_to_string(out.join(format!("figures/fig3_{name}.svg"))).unwrap());
        let mine: Vec<_> = targets.iter().filter(|t| &t["ligament"] == name).collect();
        assert_eq!(mine.len(), 4);
        // Panels in reading order: two columns, two rows.
        for (k, t) in mine.iter().enumerate() {
            let (col, row) = (k % 2, k / 2);
            let in_panel = |x: f64, y: f64| {
                (x / (svg.width / 2.0)) as usize == col && ((y - 30.0) / ((svg.height - 30.0) / 2.0)) as usize == row
            };
            let ticks: Vec<f64> = svg
                .texts
                .iter()
                .filter(|b| b.anchor == "end" && in_panel(b.x, b.y))
                .map(|b| b.text.parse::<f64>().unwrap_or_else(|_| panic!("{name}: y tick {:?}", b.text)))
                .collect();
            assert!(ticks.len() >= 3, "{name} panel {k}: ticks {ticks:?}");
            let top = ticks.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let strain = f(t, "strain_2d");
            let fitted = if strain > 0.0 { a * (b * strain).exp_m1() } else { 0.0 };
            let data = f(t, "force_3d_sag_n").max(fitted);
            if data == 0.0 {
                assert!(top <= 1.0 + 1e-12, "{name} panel {k}: slack, yet the axis reaches {top}");
                slack_panels += 1;
                let note =
                    svg.texts.iter().any(|b| in_panel(b.x, b.y) && b.text.starts_with("slack under this displacement"));
                assert!(note, "{name} panel {k} is empty and does not say why");
            } else {
                assert!(top <= 1.3 * data && top >= 0.6 * data, "{name} panel {k}: axis to {top} for data to {data}");
            }
        }
    }
    assert!(slack_panels >= 4, "{slack_panels} slack panels");
}

/// The planar reduction against its 3D-cable parent, on the literature atlas: sim #2's ranges
/// agree with an independent implementation (SciPy, issue #17: planar 24.49° / 32.12°, parent
/// 24.48° / 32.15°), and the report and figure say so.
#[test]
fn the_report_compares_the_planar_model_with_its_3d_cable_parent() {
    let dir = tempfile::tempdir().unwrap();
    let paper = std::fs::read_to_string(root().join("experiments/paper.toml")).unwrap();
    let literature = root().join("atlas_geometry/borucka2019.toml");
    let text = paper
        .replace("\"../atlas_geometry/borucka2019-plausible.toml\"", &format!("{:?}", literature.to_str().unwrap()));
    assert_ne!(text, paper, "paper.toml names its atlas as expected");
    let experiment = dir.path().join("literature.toml");
    std::fs::write(&experiment, text).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["run", experiment.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ends = |name: &str| {
        let mut r = csv::Reader::from_path(out.join(name)).unwrap();
        let h = r.headers().unwrap().clone();
        let t = h.iter().position(|c| c == "theta_deg").unwrap();
        let rows: Vec<f64> = r.records().map(|x| x.unwrap()[t].parse().unwrap()).collect();
        (format!("{:.2}", -rows[0]), format!("{:.2}", rows[rows.len() - 1]))
    };
    assert_eq!(ends("sim2.csv"), ("24.49".into(), "32.12".into()));
    assert_eq!(ends("sim2_parent.csv"), ("24.48".into(), "32.15".into()));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## The planar reduction against its 3D-cable parent"), "{report}");
    assert!(report.contains("| sim2 | 51 | -24.49 / -24.48 deg | 32.12 / 32.15 deg |"), "{report}");
    assert!(out.join("figures/reduction_sim2.svg").is_file());
}

/// A user's measurements beside the model: a θ–M curve offset from sim2's by 0.25° at its own
/// loads has an RMS difference of 0.25° (whatever the model), a load beyond the sweep is
/// counted and left out, the copy kept in the folder is drawn again by a plain `talus plot`,
/// and a malformed file is refused with its line and column, leaving the folder as it was.
#[test]
fn plot_overlays_measured_data_and_reports_its_rms_difference() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    run_paper(&out);
    let mut r = csv::Reader::from_path(out.join("sim2.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let (m, t, f) = (
        h.iter().position(|c| c == "m_ext_nm").unwrap(),
        h.iter().position(|c| c == "theta_deg").unwrap(),
        h.iter().position(|c| c == "force_PTT_n").unwrap(),
    );
    let mut text = "m_ext_nm,theta_deg,force_PTT_n\n".to_string();
    for (k, rec) in r.records().enumerate() {
        let rec = rec.unwrap();
        if k % 5 == 0 {
            let theta: f64 = rec[t].parse().unwrap();
            let force = if k % 10 == 0 { rec[f].to_string() } else { String::new() };
            text.push_str(&format!("{},{},{force}\n", &rec[m], theta + 0.25));
        }
    }
    text.push_str("7.5,40,\n");
    let measured = dir.path().join("cadaver.csv");
    std::fs::write(&measured, &text).unwrap();
    let plot =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_talus")).arg("plot").arg(&out).args(args).output().unwrap();
    let o = plot(&["--measured", measured.to_str().unwrap(), "--simulation", "sim2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let row = |report: &str, column: &str| -> Vec<String> {
        let line =
            report.lines().find(|l| l.starts_with(&format!("| {column} |"))).unwrap_or_else(|| panic!("{report}"));
        line.split('|').map(|c| c.trim().to_string()).filter(|c| !c.is_empty()).collect()
    };
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(row(&report, "theta_deg"), ["theta_deg", "11", "1", "0.250 deg", "0.250 deg"]);
    assert_eq!(row(&report, "force_PTT_n"), ["force_PTT_n", "6", "0", "0.000 N", "0.000 N"]);
    assert!(
        out.join("figures/measured_theta_sim2.svg").is_file() && out.join("figures/measured_forces_sim2.svg").is_file()
    );
    assert_eq!(std::fs::read_to_string(out.join("measured.csv")).unwrap(), text);
    // Without --simulation: the one whose range holds most measured loads (sim2 and sim3 hold
    // 11 of 12, sim1 3), the first of equals.
    let o = plot(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("`measured.csv` (the measurements this folder keeps, drawn with its figures) against sim2:"));
    let beyond = dir.path().join("beyond.csv");
    std::fs::write(
        &beyond,
        "m_ext_nm,theta_deg
9,50
",
    )
    .unwrap();
    let o = plot(&["--measured", beyond.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("no simulation's loads reach it")
            && err.contains("name the simulation to compare with"),
        "{err}"
    );
    // A malformed file is refused before it replaces the kept copy.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "m_ext_nm,theta_deg\n1,2\n2,abc\n").unwrap();
    let o = plot(&["--measured", bad.to_str().unwrap(), "--simulation", "sim2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bad.csv") && err.contains("line 3: `theta_deg` = \"abc\""), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("measured.csv")).unwrap(), text);
}

/// A report for any experiment: the angle-controlled one is titled by its own name, leaves the
/// paper's table out and says why, and keeps the sections derived from its own data.
#[test]
fn a_report_of_another_experiment_is_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("angle");
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["run", "experiments/angle_sim2.toml", "--out", out.to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.starts_with("# talus report: experiment `angle_sim2`\n"), "{report}");
    assert!(!report.contains("Section 3, number by number") && !report.contains("| #2 "), "{report}");
    assert!(report.contains("this one differs, as it has no simulation `sim1`."), "{report}");
    assert!(report.contains("| sim2_angle | 56 |"), "{report}");
    assert!(report.contains("- ATF: 4.06 mm on the plane of 20.78 mm in 3D;"), "{report}");
}

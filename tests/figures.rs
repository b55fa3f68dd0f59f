//! Figures and report: a file for each simulation, SVGs with the expected series, PNGs that
//! decode at their size, and a fresh run that reproduces the committed results/paper numbers.

use std::path::{Path, PathBuf};
use std::process::Command;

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
    for label in ["ATT", "TC", "PTT", "ATF", "CF", "PTF", "con.", "M_ext [N·m]", "force [N]"] {
        assert!(svg.contains(label), "force_sim2.svg lacks {label:?}");
    }
    assert!(svg.matches("<polyline").count() >= 7, "one polyline per series");
    assert_eq!(png_size(&fig.join("force_sim2.png")), (1000, 640));
    assert_eq!(png_size(&fig.join("fig3_PTT.png")), (1120, 860));
    assert_eq!(png_size(&fig.join("model_sim2.png")), (1440, 560));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| #2 PTT peak force, dorsiflexion [N] | 370.93 |"), "{report}");
    assert!(report.contains("![force_sim2](figures/force_sim2.png)"));
    // A row that is no number says why, from the data; the atlas's provenance is its own.
    assert!(
        report.contains("| #3 drop of the plantarflexion contact force from #2 [N] (a) | ≈ 100 | none | — |"),
        "{report}"
    );
    assert!(report.contains("(a) In #3, PTT is slack at every plantarflexion load"), "{report}");
    assert!(report.contains("This run's atlas is `borucka2019-identified`: Identified by"), "{report}");
    assert!(!report.contains("until the atlas is identified"), "{report}");
    assert!(report.contains("- ATF: 4.06 mm on the plane of 20.78 mm in 3D;"), "{report}");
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

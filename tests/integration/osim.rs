//! `talus export-osim` then `talus import-osim`: the 3D model gives back the atlas it came
//! from, on both bundled atlases and every law.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use talus::Atlas;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn talus(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_talus")).args(args).current_dir(root()).output().expect("talus runs");
    assert!(o.status.success(), "talus {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The largest difference between two atlases' coordinates and radii \[mm\]; names, A, B, E and
/// ν must be equal.
fn largest_difference(a: &Atlas, b: &Atlas) -> f64 {
    let names = |x: &Atlas| x.ligaments.iter().map(|l| l.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b));
    let mut worst: f64 = 0.0;
    let mut compare = |p: &[f64], q: &[f64]| {
        for (x, y) in p.iter().zip(q) {
            worst = worst.max((x - y).abs());
        }
    };
    for (l, m) in a.ligaments.iter().zip(&b.ligaments) {
        assert_eq!([l.a, l.b], [m.a, m.b], "{}", l.name);
        compare(&l.tfs, &m.tfs);
        compare(&l.tcs, &m.tcs);
    }
    assert_eq!(a.contacts.len(), b.contacts.len());
    for (c, d) in a.contacts.iter().zip(&b.contacts) {
        assert_eq!((&c.name, c.e, c.nu), (&d.name, d.e, d.nu));
        compare(&c.tfs_center, &d.tfs_center);
        compare(&c.tcs_center, &d.tcs_center);
        compare(&[c.tfs_radius, c.tcs_radius], &[d.tfs_radius, d.tcs_radius]);
    }
    worst
}

#[test]
fn export_then_import_gives_back_the_atlas() {
    let dir = tempfile::tempdir().unwrap();
    let mut worst: f64 = 0.0;
    for atlas in ["borucka2019.toml", "borucka2019-identified.toml"] {
        let source = root().join("atlas_geometry").join(atlas);
        for law in ["funk", "literal", "blankevoort"] {
            let stem = format!("{}_{law}", atlas.trim_end_matches(".toml"));
            let fitted = dir.path().join(format!("{stem}.json"));
            let model = dir.path().join(format!("{stem}.osim"));
            let back = dir.path().join(format!("{stem}.toml"));
            let path = |p: &Path| p.to_str().unwrap().to_string();
            talus(&["calibrate", &path(&source), "--law", law, "--out", &path(&fitted)]);
            talus(&["export-osim", &path(&fitted), "--out", &path(&model)]);
            let spatial = dir.path().join(format!("{stem}_3d.osim"));
            let o = talus(&["import-osim", &path(&spatial), "--out", &path(&back), "--side", "right"]);
            assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("carry law {law}")));
            let original = Atlas::from_file(&source).unwrap();
            let read = Atlas::from_file(&back).unwrap();
            assert_eq!(read.meta.side, "right");
            let d = largest_difference(&original, &read);
            assert!(d <= 1e-12, "{stem}: {d:e} mm");
            worst = worst.max(d);
            // The planar model reads back as the planar cables: projected points, fitted A, B.
            let planar = dir.path().join(format!("{stem}_planar.toml"));
            talus(&["import-osim", &path(&model), "--out", &path(&planar)]);
            let planar = Atlas::from_file(&planar).unwrap();
            assert!(planar.ligaments.iter().all(|l| l.tfs[2] == 0.0 && l.tcs[2] == 0.0));
        }
    }
    println!("export -> import: largest difference {worst:e} mm over 2 atlases x 3 laws");
}

#[test]
fn a_results_folder_exports_every_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("osim");
    let o = talus(&["export-osim", "results/paper", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    for f in ["fitted.osim", "fitted_3d.osim", "sim3_fitted.osim", "sim3_fitted_3d.osim"] {
        assert!(out.join(f).is_file(), "{f} missing: {stdout}");
        assert!(stdout.contains(f), "{stdout}");
    }
    // The provenance names the source file and its hash.
    let text = std::fs::read_to_string(out.join("sim3_fitted.osim")).unwrap();
    let json = std::fs::read(root().join("results/paper/sim3_fitted.json")).unwrap();
    assert!(text.contains(&talus::io::sha256_hex(&json)));
    assert!(text.contains("<PlanarJoint name=\"ankle\">"));
}

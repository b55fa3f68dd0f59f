//! Every parser of talus, fed seeded random mutations of the bundled TOML, CSV, JSON and NIST
//! files (bytes deleted, inserted, replaced, lines duplicated or dropped, numbers swapped for
//! nan, inf, 1e308, -1, 0 or text, the file cut short): each returns Ok or an error, never
//! panics, and what it accepts is what its validation promises (finite values).

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use talus::calibration::fitted::FittedModel;
use talus::calibration::tensile::TensileData;
use talus::certify::nist::Dataset;
use talus::experiment::Experiment;
use talus::formats::tables::SweepTable;
use talus::geometry::atlas::Atlas;
use talus::identify::Identification;
use talus::io::job::Job;
use talus::studies::{Overrides, Study};

const REPO: &str = env!("CARGO_MANIFEST_DIR");

/// Tokens a number may be swapped for.
const TOKENS: [&str; 12] =
    ["nan", "inf", "-inf", "1e308", "-1", "0", "-0.0", "1e-320", "\"x\"", "", "[]", "18446744073709551616"];

/// One edit of a file.
#[derive(Clone, Debug)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, u8),
    Replace(usize, u8),
    DuplicateLine(usize),
    DropLine(usize),
    Number(usize, usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1usize..16).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Insert(p, b)),
        (any::<usize>(), prop::sample::select(b"0123456789.-+eE,\"[]{}=\n#:x ".to_vec()))
            .prop_map(|(p, b)| Edit::Replace(p, b)),
        any::<usize>().prop_map(Edit::DuplicateLine),
        any::<usize>().prop_map(Edit::DropLine),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Number(p, t)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

/// The byte ranges of the numbers in a text.
fn numbers(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut found = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let start_ok =
            bytes[i].is_ascii_digit() || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if start_ok && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric()) {
            let s = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            found.push((s, i));
        } else {
            i += 1;
        }
    }
    found
}

fn line_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut s = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            spans.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < bytes.len() {
        spans.push((s, bytes.len()));
    }
    spans
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            Edit::Delete(p, k) => {
                let p = p % n;
                let end = (p + k).min(bytes.len());
                bytes.drain(p.min(end)..end);
            }
            Edit::Insert(p, b) => bytes.insert(p % (bytes.len() + 1), b),
            Edit::Replace(p, b) => {
                if !bytes.is_empty() {
                    bytes[p % n] = b
                }
            }
            Edit::DuplicateLine(p) | Edit::DropLine(p) => {
                let lines = line_spans(&bytes);
                if let Some(&(s, t)) = lines.get(p % lines.len().max(1)) {
                    let line = bytes[s..t].to_vec();
                    if matches!(e, Edit::DropLine(_)) {
                        bytes.drain(s..t);
                    } else {
                        bytes.splice(t..t, line);
                    }
                }
            }
            Edit::Number(p, t) => {
                let nums = numbers(&bytes);
                if let Some(&(s, end)) = nums.get(p % nums.len().max(1)) {
                    bytes.splice(s..end, TOKENS[t].bytes());
                }
            }
            Edit::Truncate(p) => bytes.truncate(p % n),
        }
    }
    bytes
}

/// A bundled file with its relative paths made absolute, so that the copy reads the same
/// neighbours.
fn bundled(path: &str) -> Vec<u8> {
    let text = std::fs::read_to_string(Path::new(REPO).join(path)).unwrap();
    text.replace("\"../atlas_geometry/", &format!("\"{REPO}/atlas_geometry/"))
        .replace("experiment = \"", &format!("experiment = \"{REPO}/experiments/"))
        .into_bytes()
}

fn config() -> Config {
    Config { cases: 400, rng_seed: RngSeed::Fixed(2019), failure_persistence: None, ..Config::default() }
}

/// Writes `bytes` as `name` in a fresh folder and hands its path to `parse`.
fn with_file<T>(name: &str, bytes: &[u8], parse: impl FnOnce(&Path) -> T) -> T {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    parse(&path)
}

fn finite_atlas(a: &Atlas) -> bool {
    a.ligaments
        .iter()
        .all(|l| l.tfs.iter().chain(&l.tcs).chain([&l.a, &l.b]).all(|v| v.is_finite()) && l.a > 0.0 && l.b > 0.0)
        && a.contacts.iter().all(|c| {
            c.tfs_center
                .iter()
                .chain(&c.tcs_center)
                .chain([&c.tfs_radius, &c.tcs_radius, &c.e, &c.nu])
                .all(|v| v.is_finite())
        })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn atlas(edits in prop::collection::vec(edit(), 1..4), literature in any::<bool>()) {
        let src = if literature { "atlas_geometry/borucka2019.toml" } else { "atlas_geometry/borucka2019-identified.toml" };
        let bytes = apply(bundled(src), &edits);
        if let Ok(a) = with_file("atlas.toml", &bytes, |p| Atlas::from_file(p)) {
            prop_assert!(finite_atlas(&a), "accepted a non-finite atlas");
        }
    }

    #[test]
    fn experiment(edits in prop::collection::vec(edit(), 1..4), which in 0usize..3) {
        let src = ["experiments/paper.toml", "experiments/angle_sim2.toml", "experiments/study_base.toml"][which];
        let bytes = apply(bundled(src), &edits);
        if let Ok(e) = with_file("experiment.toml", &bytes, |p| Experiment::from_file(p)) {
            prop_assert!(finite_atlas(&e.atlas));
            prop_assert!(e.file.simulations.iter().all(|s| s.steps >= 2));
        }
    }

    #[test]
    fn study(edits in prop::collection::vec(edit(), 1..4), which in 0usize..3) {
        let src = ["experiments/monte_carlo.toml", "experiments/sobol.toml", "experiments/sensitivity_oat.toml"][which];
        let bytes = apply(bundled(src), &edits);
        if let Ok(s) = with_file("study.toml", &bytes, |p| Study::from_file(p, &Overrides::default())) {
            prop_assert!(s.design.scales.iter().all(|v| v.is_finite() && *v > 0.0));
            prop_assert!(s.design.len() <= talus::studies::MAX_RUNS);
        }
    }

    #[test]
    fn identification(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(bundled("experiments/identify_paper.toml"), &edits);
        let _ = with_file("identify.toml", &bytes, |p| Identification::from_file(p));
    }

    #[test]
    fn fitted_model(edits in prop::collection::vec(edit(), 1..4), sim3 in any::<bool>()) {
        let src = if sim3 { "results/paper/sim3_fitted.json" } else { "results/paper/fitted.json" };
        let bytes = apply(bundled(src), &edits);
        if let Ok(f) = with_file("fitted.json", &bytes, |p| FittedModel::from_file(p)) {
            prop_assert!(finite_atlas(f.atlas()));
            prop_assert!(f.fits().iter().all(|l| l.a.is_finite() && l.b.is_finite()));
            prop_assert!(talus::PlanarModel::from_fitted(&f).is_ok() || f.fits().len() != f.atlas().ligaments.len());
        }
    }

    #[test]
    fn tensile_csv(edits in prop::collection::vec(edit(), 1..4)) {
        let mut text = String::from("# specimen\nstrain,force_n,sigma_n\n");
        for i in 1..=8 {
            let e = 0.01 * f64::from(i);
            text.push_str(&format!("{e},{},0.5\n", 2.0 * (30.0 * e).exp_m1()));
        }
        let bytes = apply(text.into_bytes(), &edits);
        if let Ok(d) = with_file("data.csv", &bytes, TensileData::from_csv) {
            prop_assert!(d.strain.iter().chain(&d.force).all(|v| v.is_finite()));
            prop_assert!(d.sigma.iter().flatten().all(|s| s.is_finite() && *s > 0.0));
        }
    }

    #[test]
    fn sweep_csv(edits in prop::collection::vec(edit(), 1..4), which in 0usize..3) {
        let name = ["sim1", "sim2", "sim3"][which];
        let bytes = apply(bundled(&format!("results/paper/{name}.csv")), &edits);
        if let Ok(t) = with_file("sim.csv", &bytes, |p| SweepTable::from_csv(p, 51)) {
            // A table that reads has every column its readers take, and finite angles.
            let theta = t.column("theta_deg");
            prop_assert!(theta.is_some(), "accepted a sweep CSV without theta_deg");
            prop_assert!(theta.unwrap().iter().all(|v| v.is_finite()), "accepted a non-finite angle");
        }
    }

    #[test]
    fn nist_dataset(edits in prop::collection::vec(edit(), 1..4), which in 0usize..6) {
        let name = ["Misra1a", "Thurber", "MGH09", "Lanczos3", "BoxBOD", "Eckerle4"][which];
        let bytes = apply(bundled(&format!("data/nist-strd/{name}.dat")), &edits);
        if let Ok(text) = String::from_utf8(bytes) {
            let _ = Dataset::from_text(&text, Path::new("mutated.dat"));
        }
    }

    #[test]
    fn curve_csv(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(b"m_ext_nm,theta_deg\n-5,-23.5\n-1,-12.0\n0,0.5\n1,10.2\n5,35.7\n".to_vec(), &edits);
        let read = |path: &Path| talus::identify::read_curve(path, ("m_ext_nm", "theta_deg"));
        if let Ok(points) = with_file("curve.csv", &bytes, read) {
            prop_assert!(points.iter().all(|(m, t)| m.is_finite() && t.is_finite()));
        }
    }

    #[test]
    fn osim_model(edits in prop::collection::vec(edit(), 1..4), planar in any::<bool>()) {
        let src = if planar { "results/paper/fitted.osim" } else { "results/paper/fitted_3d.osim" };
        let bytes = apply(bundled(src), &edits);
        if let Ok(text) = String::from_utf8(bytes) {
            let options = talus::geometry::osim::ImportOptions::default();
            if let Ok(imported) = talus::geometry::osim::import_atlas(&text, Path::new("mutated.osim"), &options) {
                prop_assert!(finite_atlas(&imported.atlas), "imported a non-finite atlas");
            }
        }
    }

    #[test]
    fn summary_json(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(bundled("results/paper/summary.json"), &edits);
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("summary.json"), &bytes).unwrap();
        let _ = talus::formats::read_summary(dir.path());
    }
}

/// A job manifest mutated: Job::reopen refuses or accepts it, and never panics.
#[test]
fn manifests() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("e.toml");
    std::fs::write(&input, "x").unwrap();
    let out: PathBuf = dir.path().join("out");
    let spec = talus::io::job::JobSpec {
        kind: "run",
        main: input.clone(),
        inputs: vec![input.clone()],
        command: vec!["run".into(), "e.toml".into()],
        resumable: false,
        layout: |_, _| None,
    };
    let job = Job::open(&out, &spec, talus::io::job::Reuse::Replace).unwrap();
    talus::io::write_atomic(&out.join("sim.csv"), b"1\n").unwrap();
    job.finish().unwrap();
    let manifest = std::fs::read(out.join("manifest.json")).unwrap();
    let mut runner = proptest::test_runner::TestRunner::new(config());
    runner
        .run(&prop::collection::vec(edit(), 1..4), |edits| {
            std::fs::write(out.join("manifest.json"), apply(manifest.clone(), &edits)).unwrap();
            let _ = Job::reopen(&out, "run", &[], |_, _| None);
            let _ = Job::open(&out, &spec, talus::io::job::Reuse::Resume);
            Ok(())
        })
        .unwrap();
}

/// The numbers of an atlas file that are values of its own (not inside a string), with the key
/// of the line they stand on: `(start, end, key)` in bytes of the whole text.
fn atlas_values(text: &str) -> Vec<(usize, usize, String)> {
    let mut found = Vec::new();
    let mut offset = 0;
    let mut in_text = false;
    for line in text.split_inclusive('\n') {
        let quotes = line.matches("\"\"\"").count();
        let outside = !in_text && quotes == 0;
        in_text ^= quotes % 2 == 1;
        if let Some(eq) = line.find('=').filter(|_| outside) {
            let key = line[..eq].trim();
            let value = &line[eq + 1..];
            if !key.is_empty() && !key.starts_with('#') && !value.trim_start().starts_with('"') {
                let at = offset + eq + 1;
                for (s, e) in numbers(value.as_bytes()) {
                    // In an inline table (`{ lower = 0.0 }`) the key is the nearest one before.
                    let inner = value[..s].rfind('=').map(|k| value[..k].trim_end());
                    let inner =
                        inner.map(|t| &t[t.rfind(|c: char| !(c.is_alphanumeric() || c == '_')).map_or(0, |i| i + 1)..]);
                    found.push((at + s, at + e, inner.filter(|k| !k.is_empty()).unwrap_or(key).to_string()));
                }
            }
        }
        offset += line.len();
    }
    found
}

/// Every leaf of a JSON value with its path, in order.
fn leaves(v: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    fn walk(v: &serde_json::Value, at: String, out: &mut Vec<(String, serde_json::Value)>) {
        match v {
            serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| walk(x, format!("{at}.{k}"), out)),
            serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| walk(x, format!("{at}[{i}]"), out)),
            leaf => out.push((at, leaf.clone())),
        }
    }
    let mut out = Vec::new();
    walk(v, String::new(), &mut out);
    out
}

/// Both sides of every fractional value of the file `path`, one at a time: moved by one part in
/// a billion it is accepted and read as written (the rest unchanged, as `read` shows it); made
/// `nan` it is refused, and the error names the value's key. The expectation comes from the file
/// alone: the key is read off the edited line, the value parsed from its own text. Keys for
/// which `good_side` is false have only their bad side checked. Returns how many were checked.
fn both_sides_of_every_value<T>(
    path: &str,
    name: &str,
    parse: impl Fn(&Path) -> talus::error::Result<T>,
    read: impl Fn(&T) -> serde_json::Value,
    good_side: impl Fn(&str) -> bool,
) -> usize {
    let text = String::from_utf8(bundled(path)).unwrap();
    let before = read(&with_file(name, text.as_bytes(), &parse).unwrap());
    let mut checked = 0;
    for (s, e, key) in atlas_values(&text) {
        let token = &text[s..e];
        if !token.contains('.') {
            continue; // a count, not a measurement
        }
        if good_side(&key) {
            let v: f64 = token.parse().unwrap();
            let moved = v * (1.0 + 1e-9) + if v == 0.0 { 1e-12 } else { 0.0 };
            let good = format!("{}{moved:?}{}", &text[..s], &text[e..]);
            let after = read(
                &with_file(name, good.as_bytes(), &parse)
                    .unwrap_or_else(|err| panic!("{path}: {key} = {moved:?} (was {token}) refused: {err}")),
            );
            // Exactly one number of what was read changed, from the value to the edit.
            let (was, now) = (leaves(&before), leaves(&after));
            assert_eq!(was.len(), now.len(), "{path}: {key}: the edit changed the shape of what was read");
            let changed: Vec<_> = was.iter().zip(&now).filter(|(a, b)| a != b).collect();
            assert_eq!(changed.len(), 1, "{path}: {key}: {} values changed for one edit: {changed:?}", changed.len());
            let ((at, a), (_, b)) = changed[0];
            assert_eq!((a.as_f64(), b.as_f64()), (Some(v), Some(moved)), "{path}: {key}: {at} read wrong");
        }
        let bad = format!("{}nan{}", &text[..s], &text[e..]);
        let err = with_file(name, bad.as_bytes(), &parse)
            .map(|_| ())
            .expect_err(&format!("{path}: {key} = nan (was {token}) accepted"));
        // Named by its key, or by a field path that ends in it (`bounds.A` for `A` in [bounds]).
        let err = err.to_string();
        let named =
            err.contains(&format!("`{key}")) || err.contains(&format!(".{key}`")) || err.contains(&format!(".{key}["));
        assert!(named, "{path}: {key} = nan: the error does not name it: {err}");
        checked += 1;
    }
    checked
}

/// The experiments' and studies' values, both sides (see [`both_sides_of_every_value`]).
#[test]
fn every_experiment_and_study_value_is_read_as_written_and_a_nan_there_is_refused_by_its_key() {
    let mut checked = 0;
    for path in ["experiments/paper.toml", "experiments/angle_sim2.toml"] {
        checked += both_sides_of_every_value(
            path,
            "experiment.toml",
            |p| Experiment::from_file(p),
            |e| serde_json::to_value(&e.file).unwrap(),
            |_| true,
        );
    }
    for path in ["experiments/monte_carlo.toml", "experiments/sobol.toml", "experiments/sensitivity_oat.toml"] {
        checked += both_sides_of_every_value(
            path,
            "study.toml",
            |p| Study::from_file(p, &Overrides::default()),
            |s| serde_json::to_value(&s.file).unwrap(),
            |_| true,
        );
    }
    assert!(checked >= 10, "{checked} values checked");
}

/// Both sides of every value of the literature atlas, one at a time: moved by one part in a
/// billion it is accepted and read as written (the rest unchanged); made `nan` it is refused,
/// and the error names the value's key. The expectation comes from the file alone: the key is
/// read off the edited line, the value parsed from its own text.
#[test]
fn every_atlas_value_is_read_as_written_and_a_nan_there_is_refused_by_its_key() {
    let path = "atlas_geometry/borucka2019.toml";
    let text = String::from_utf8(bundled(path)).unwrap();
    let original = with_file("atlas.toml", text.as_bytes(), |p| Atlas::from_file(p)).unwrap();
    let values = atlas_values(&text);
    assert!(values.len() >= 50, "{} values found", values.len());
    let mut checked = 0;
    for (s, e, key) in &values {
        let token = &text[*s..*e];
        if !token.contains('.') {
            continue; // a count, not a measurement
        }
        // The spheres touch at neutral, so a sphere's centre or radius moved either way may
        // make them penetrate, which an atlas refuses by design: their good side is not
        // decided by the file alone, and only their bad side is checked.
        if !key.ends_with("_center") && !key.ends_with("_radius") {
            let v: f64 = token.parse().unwrap();
            let moved = v * (1.0 + 1e-9) + if v == 0.0 { 1e-12 } else { 0.0 };
            let good = format!("{}{moved:?}{}", &text[..*s], &text[*e..]);
            let read = with_file("atlas.toml", good.as_bytes(), |p| Atlas::from_file(p))
                .unwrap_or_else(|err| panic!("{key} = {moved:?} (was {token}) refused: {err}"));
            let before = serde_json::to_value(&original).unwrap().to_string();
            let after = serde_json::to_value(&read).unwrap().to_string();
            assert_ne!(before, after, "{key}: the edit to {moved:?} was not read");
            let restored = after.replace(&format!("{moved:?}"), &format!("{v:?}"));
            assert_eq!(restored, before, "{key}: more than the value changed");
        }
        let bad = format!("{}nan{}", &text[..*s], &text[*e..]);
        let err = with_file("atlas.toml", bad.as_bytes(), |p| Atlas::from_file(p))
            .map(|_| ())
            .expect_err(&format!("{key} = nan (was {token}) accepted"));
        assert!(err.to_string().contains(&format!("`{key}")), "{key} = nan: the error does not name it: {err}");
        checked += 1;
    }
    assert!(checked >= 50, "{checked} values checked");
}

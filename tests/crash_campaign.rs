//! A crash campaign: `run`, `study` (whole, and one shard of two), `batch` and `identify`, each
//! killed with SIGKILL at seeded random instants of its run, then resumed (a study) or rerun (the
//! others). After every kill the folder must hold, byte for byte, the files of an uninterrupted
//! run (identify.json's `seconds`, a wall time, aside), its manifest must record exactly them,
//! and no file outside the folder may have changed.
//!
//! CI runs a seeded subset (6 kills per job, 30 in all); the full campaign, 50 per job (250),
//! is `cargo test --release --test crash_campaign -- --ignored`. Its own test binary: it times
//! kills against wall clock, which other tests running beside it would skew.

#![cfg(unix)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A tiny deterministic generator (64-bit LCG, high bits), independent of talus's.
struct Draw(u64);

impl Draw {
    /// A uniform number in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The inputs every job reads, all inside `dir` so that the check of "nothing outside the
/// folder changed" covers them: the bundled atlas, the paper's experiment, a Monte Carlo study,
/// two atlases for a batch and a small identification.
fn inputs(dir: &Path) {
    let copy = |from: &str, to: &str, edits: &[(&str, &str)]| {
        let mut text = std::fs::read_to_string(root().join(from)).unwrap();
        for (a, b) in edits {
            assert!(text.contains(a), "{from} has no {a:?}");
            text = text.replace(a, b);
        }
        let path = dir.join(to);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    };
    copy("atlas_geometry/borucka2019-map.toml", "atlas.toml", &[]);
    copy("atlas_geometry/borucka2019.toml", "atlases/literature.toml", &[]);
    copy("atlas_geometry/borucka2019-map.toml", "atlases/map.toml", &[]);
    copy("experiments/paper.toml", "exp.toml", &[("../atlas_geometry/borucka2019-plausible.toml", "atlas.toml")]);
    copy("experiments/study_base.toml", "base.toml", &[("../atlas_geometry/borucka2019.toml", "atlas.toml")]);
    copy(
        "experiments/monte_carlo.toml",
        "mc.toml",
        &[("experiment = \"study_base.toml\"", "experiment = \"base.toml\""), ("bootstrap = 1000", "bootstrap = 50")],
    );
    std::fs::write(
        dir.join("id.toml"),
        "name = \"crash\"\nexperiment = \"base.toml\"\nstarts = 4\nmax_iterations = 60\n\
         [[parameter]]\npattern = \"PTT.tfs.y\"\nbound = 3.0\n\
         [[target]]\noutput = \"sim2.dorsiflexion_deg\"\nvalue = 24.0\n",
    )
    .unwrap();
}

/// One job of the campaign: its arguments (the folder is `out`), and the arguments that complete
/// it after a kill.
struct Job {
    name: &'static str,
    args: Vec<&'static str>,
    recover: Vec<&'static str>,
}

fn jobs() -> Vec<Job> {
    let study = ["study", "mc.toml", "--samples", "400", "--threads", "2", "--out", "out"];
    let shard = ["study", "mc.toml", "--samples", "400", "--threads", "2", "--shard", "2/2", "--out", "out"];
    let with = |args: &[&'static str], extra: &'static str| [args, &[extra]].concat();
    vec![
        Job {
            name: "run",
            args: vec!["run", "exp.toml", "--out", "out"],
            recover: vec!["run", "exp.toml", "--out", "out"],
        },
        Job { name: "study", args: study.to_vec(), recover: with(&study, "--resume") },
        Job { name: "study shard", args: shard.to_vec(), recover: with(&shard, "--resume") },
        Job {
            name: "batch",
            args: vec!["batch", "atlases", "--experiment", "exp.toml", "--out", "out"],
            recover: vec!["batch", "atlases", "--experiment", "exp.toml", "--out", "out"],
        },
        Job {
            name: "identify",
            args: vec!["identify", "id.toml", "--out", "out"],
            recover: vec!["identify", "id.toml", "--out", "out"],
        },
    ]
}

fn talus(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_talus"));
    c.current_dir(dir).args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

/// Every file under `dir` (relative name → bytes), the folder `skip` left out; identify.json
/// without its wall time, and the manifest as its list of outputs with their hashes (the hash
/// of identify.json, which holds the wall time, aside).
fn contents(dir: &Path, skip: Option<&Path>) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, skip: Option<&Path>, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(listing) = std::fs::read_dir(dir) else { return };
        for e in listing {
            let path = e.unwrap().path();
            if Some(path.as_path()) == skip {
                continue;
            }
            if path.is_dir() {
                walk(base, &path, skip, out);
                continue;
            }
            let name = path.strip_prefix(base).unwrap().display().to_string();
            let bytes = std::fs::read(&path).unwrap();
            let file = path.file_name().unwrap().to_string_lossy().into_owned();
            let bytes = match file.as_str() {
                "identify.json" => {
                    let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                    v.as_object_mut().unwrap().remove("seconds");
                    v.to_string().into_bytes()
                }
                "manifest.json" => {
                    let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                    let outputs: Vec<String> = v["outputs"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|o| {
                            let path = o["path"].as_str().unwrap();
                            let hash = if path == "identify.json" { "" } else { o["sha256"].as_str().unwrap() };
                            format!("{path} {hash}")
                        })
                        .collect();
                    format!("finished {} recorded {} {outputs:?}", v["finished"], v["recorded"]).into_bytes()
                }
                _ => bytes,
            };
            out.insert(name, bytes);
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, skip, &mut out);
    out
}

/// The names on which two folders differ.
fn differences(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>) -> Vec<String> {
    let mut names: Vec<&String> = a.keys().chain(b.keys()).collect();
    names.sort();
    names.dedup();
    names.into_iter().filter(|n| a.get(*n) != b.get(*n)).cloned().collect()
}

/// Kills each job `kills` times at instants drawn uniformly over 1.2 times its uninterrupted
/// run, recovers it, and returns the differences found, one line each (none expected).
fn campaign(kills: usize, seed: u64) -> Vec<String> {
    let mut draw = Draw(seed);
    let mut found = Vec::new();
    let (mut landed, mut total) = (0, 0);
    for job in jobs() {
        let reference_dir = tempfile::tempdir().unwrap();
        inputs(reference_dir.path());
        let t = Instant::now();
        let o = talus(reference_dir.path(), &job.args).output().unwrap();
        let span = t.elapsed();
        assert!(o.status.success(), "{}: {}", job.name, String::from_utf8_lossy(&o.stderr));
        let reference = contents(&reference_dir.path().join("out"), None);
        assert!(reference.len() >= 3, "{}: {reference:?}", job.name);
        for k in 0..kills {
            let dir = tempfile::tempdir().unwrap();
            inputs(dir.path());
            let out = dir.path().join("out");
            let before = contents(dir.path(), Some(&out));
            let at = span.mul_f64(1.2 * draw.unit());
            let mut child = talus(dir.path(), &job.args).spawn().unwrap();
            std::thread::sleep(at);
            let still_running = child.try_wait().unwrap().is_none();
            child.kill().unwrap();
            child.wait().unwrap();
            landed += usize::from(still_running);
            total += 1;
            let o = talus(dir.path(), &job.recover).output().unwrap();
            let context = format!("{} kill {k} at {:.1} ms of {:.1}", job.name, ms(at), ms(span));
            if !o.status.success() {
                found.push(format!("{context}: the recovery failed: {}", String::from_utf8_lossy(&o.stderr)));
                continue;
            }
            let diff = differences(&reference, &contents(&out, None));
            if !diff.is_empty() {
                found.push(format!("{context}: differs in {diff:?}"));
            }
            let outside = differences(&before, &contents(dir.path(), Some(&out)));
            if !outside.is_empty() {
                found.push(format!("{context}: changed outside its folder: {outside:?}"));
            }
        }
    }
    eprintln!("{total} kills, {landed} of them while the job ran; {} differences", found.len());
    assert!(landed * 2 > total, "only {landed} of {total} kills landed while a job ran: the instants are off");
    found
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

#[test]
fn killed_jobs_recover_to_the_files_of_an_uninterrupted_run() {
    let found = campaign(6, 20261223);
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
#[ignore = "the full campaign, 250 kills: cargo test --release --test crash_campaign -- --ignored"]
fn the_full_crash_campaign() {
    let found = campaign(50, 2019);
    assert!(found.is_empty(), "{}", found.join("\n"));
}

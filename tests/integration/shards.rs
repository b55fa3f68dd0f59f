//! A study split into shards (`--shard K/N`) and merged (`talus study merge`) gives the files of
//! one unsharded run byte for byte; a design given with `--samples-from` runs as given.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::folder::hashes;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn talus(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_talus")).current_dir(dir).args(args).output().unwrap();
    assert!(out.status.success(), "talus {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A Sobol study with second order and a group (the two E of the cartilage as one factor), so
/// that every part of the design and the analysis passes through the merge.
fn study(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/sobol.toml"))
        .unwrap()
        .replace(
            "experiment = \"study_base.toml\"",
            &format!("experiment = {:?}", root().join("experiments/study_base.toml")),
        )
        .replace("seed = 7", "seed = 7\nsecond_order = true")
        .replace("pattern = \"*.E\"\nscale = 3.0", "pattern = \"*.E\"\nscale = 3.0\ngroup = \"cartilage\"");
    let path = dir.join("sobol.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn four_merged_shards_are_the_unsharded_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    study(d);
    talus(d, &["study", "sobol.toml", "--samples", "16", "--threads", "2", "--out", "whole"]);
    // Shards in another order of completion, with other thread counts.
    for k in [3, 1, 4, 2] {
        let threads = if k % 2 == 0 { "1" } else { "2" };
        let out = talus(
            d,
            &[
                "study",
                "sobol.toml",
                "--samples",
                "16",
                "--threads",
                threads,
                "--shard",
                &format!("{k}/4"),
                "--out",
                &format!("s{k}"),
            ],
        );
        assert!(out.contains(&format!("shard {k}/4")), "{out}");
    }
    let merged = talus(d, &["study", "merge", "s2", "s4", "s1", "s3", "--out", "merged"]);
    assert!(merged.contains("merged 4 shards"), "{merged}");
    let (whole, merged) = (hashes(&d.join("whole")), hashes(&d.join("merged")));
    assert!(whole.len() >= 6 && whole.contains_key("sobol_s2.csv"), "{whole:?}");
    assert_eq!(whole, merged);
    // 16 rows of 2 × 9 + 2 = 20 samples (8 coordinates and the cartilage group as factors).
    let samples = std::fs::read_to_string(d.join("merged/samples.csv")).unwrap();
    assert_eq!(samples.lines().count(), 1 + 16 * 20);
    // Each shard holds its slice only.
    let s1 = std::fs::read_to_string(d.join("s1/samples.csv")).unwrap();
    assert_eq!(s1.lines().count(), 1 + 80);

    // One output of one finished shard ×1.5, as a copy between machines might garble it: the
    // merge refuses it, naming the file and the shard, and writes nothing.
    let path = d.join("s3/samples.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let last = lines.last_mut().unwrap();
    let (head, value) = last.rsplit_once(',').unwrap();
    *last = format!("{head},{}", value.parse::<f64>().unwrap() * 1.5);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_talus"))
        .current_dir(d)
        .args(["study", "merge", "s1", "s2", "s3", "s4", "--out", "tampered"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a tampered shard was merged");
    assert!(err.contains("s3/samples.csv") && err.contains("changed since") && err.contains("--shard 3/4"), "{err}");
    assert!(!d.join("tampered/samples.csv").exists());
}

#[test]
fn a_design_given_back_runs_as_the_generated_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    study(d);
    talus(d, &["study", "sobol.toml", "--samples", "8", "--out", "made", "--export-salib"]);
    talus(d, &["study", "sobol.toml", "--samples-from", "made/salib/X.txt", "--out", "given", "--export-salib"]);
    let (made, given) = (hashes(&d.join("made")), hashes(&d.join("given")));
    for file in ["samples.csv", "sobol.csv", "sobol_s2.csv", "salib/X.txt", "salib/Y.txt", "salib/problem.json"] {
        assert_eq!(made[file], given[file], "{file}");
    }
    assert_ne!(made["study.json"], given["study.json"], "the given design is recorded by its hash");
    let manifest = std::fs::read_to_string(d.join("given/manifest.json")).unwrap();
    assert!(manifest.contains("X.txt"), "the design file is an input of the run");
}

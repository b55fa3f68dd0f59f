//! A seeded campaign over output folders: 400 random sequences of jobs (two kinds, one resumable)
//! that finish, fail or are killed, with every way of taking a folder (replace, resume, force),
//! user files dropped in between and inputs edited. The expected outcome of each step comes
//! from a small model of the rules written here, not from the code: a user's file is never
//! removed, not even by --force; a folder is taken only when every file in it is the previous
//! job's (recorded, or journaled by a killed one); a resume refuses a changed input; and a
//! finished folder's manifest lists exactly its files.
//!
//! A test binary of its own, not a module of tests/integration: it takes and drops folder locks
//! in-process, one step right after another, and a subprocess that another test spawns from the
//! same process holds a copy of every open file between its fork and its exec, the lock's
//! included, for long enough to fail the next step of a sequence now and then.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use talus::io::job::{Job, JobSpec, Reuse, JOURNAL, MANIFEST};

/// Who wrote a file of the folder.
#[derive(Clone, Debug, PartialEq)]
enum Owner {
    User,
    Job,
}

/// The model's view of the manifest (and journal) a job left.
#[derive(Clone, Debug)]
struct Recorded {
    kind: usize,
    finished: bool,
    /// The files the job wrote or kept: recorded when it finished or returned an error,
    /// journaled when it was killed.
    files: Vec<String>,
    input_version: u32,
}

#[derive(Default)]
struct Model {
    files: BTreeMap<String, Owner>,
    manifest: Option<Recorded>,
    versions: [u32; 2],
}

const KINDS: [&str; 2] = ["run", "study"];

impl Model {
    /// Whether taking the folder for `kind` with `reuse` succeeds, by the rules.
    fn admits(&self, kind: usize, reuse: Reuse) -> bool {
        let resumable = kind == 1;
        let Some(m) = &self.manifest else { return self.files.is_empty() };
        if !self.files.keys().all(|f| m.files.contains(f)) {
            return false;
        }
        match reuse {
            Reuse::Force => true,
            _ if m.kind != kind => false,
            Reuse::Resume => m.input_version == self.versions[kind],
            Reuse::Replace => m.finished || !resumable,
        }
    }
}

/// A tiny deterministic generator (64-bit LCG, high bits), independent of talus's.
struct Draw(u64);

impl Draw {
    fn below(&mut self, n: u64) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

fn listing(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name != MANIFEST && name != JOURNAL {
                out.push(name);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn output_folders_follow_their_rules_over_random_job_sequences() {
    let mut draw = Draw(2019);
    let mut steps = 0;
    for sequence in 0..400 {
        let tmp = tempfile::tempdir().unwrap();
        let inputs: Vec<PathBuf> = (0..2).map(|k| tmp.path().join(format!("{}.toml", KINDS[k]))).collect();
        for i in &inputs {
            std::fs::write(i, "v0").unwrap();
        }
        let out = tmp.path().join("out");
        let mut model = Model::default();
        for step in 0..1 + draw.below(8) {
            steps += 1;
            let context = format!("sequence {sequence}, step {step}");
            match draw.below(6) {
                0 => {
                    let name = format!("user{}.txt", draw.below(3));
                    std::fs::create_dir_all(&out).unwrap();
                    std::fs::write(out.join(&name), "mine").unwrap();
                    model.files.insert(name, Owner::User);
                }
                1 => {
                    let k = draw.below(2) as usize;
                    model.versions[k] += 1;
                    std::fs::write(&inputs[k], format!("v{}", model.versions[k])).unwrap();
                }
                _ => {
                    let kind = draw.below(2) as usize;
                    let reuse = [Reuse::Replace, Reuse::Resume, Reuse::Force][draw.below(3) as usize];
                    let spec = JobSpec {
                        kind: KINDS[kind],
                        main: inputs[kind].clone(),
                        inputs: vec![inputs[kind].clone()],
                        command: vec![KINDS[kind].into(), format!("{}.toml", KINDS[kind])],
                        resumable: kind == 1,
                        layout: |_, _| None,
                    };
                    let expected = model.admits(kind, reuse);
                    let result = Job::open(&out, &spec, reuse);
                    assert_eq!(result.is_ok(), expected, "{context}: {reuse:?} {} -> {result:?}", KINDS[kind]);
                    let Ok(job) = result else {
                        // A refusal changes nothing.
                        assert_eq!(listing(&out), model.files.keys().cloned().collect::<Vec<_>>(), "{context}");
                        continue;
                    };
                    let users: Vec<&String> =
                        model.files.iter().filter(|(_, o)| **o == Owner::User).map(|(f, _)| f).collect();
                    assert!(users.is_empty(), "{context}: a folder holding the user's {users:?} was taken");
                    // What taking the folder removed, by the rules: everything, which was the
                    // previous job's, except for a resume, which keeps it.
                    if reuse != Reuse::Resume {
                        model.files.clear();
                    }
                    let version = model.versions[kind];
                    let ending = draw.below(3);
                    let written: Vec<String> = (0..draw.below(4)).map(|i| format!("{}_{i}.csv", KINDS[kind])).collect();
                    for f in &written {
                        talus::io::write_atomic(&out.join(f), b"1").unwrap();
                        model.files.insert(f.clone(), Owner::Job);
                    }
                    let files: Vec<String> = model.files.keys().cloned().collect();
                    if ending == 2 {
                        // Killed: no destructor runs, so the folder keeps the manifest written at
                        // the start and the journal (both restored here after the drop that
                        // releases the lock).
                        let start = std::fs::read(out.join(MANIFEST)).unwrap();
                        let journal = std::fs::read(out.join(JOURNAL)).unwrap();
                        drop(job);
                        std::fs::write(out.join(MANIFEST), start).unwrap();
                        std::fs::write(out.join(JOURNAL), journal).unwrap();
                    } else if ending == 0 {
                        let manifest = job.finish().unwrap();
                        let listed: Vec<String> = manifest.outputs.iter().map(|o| o.path.clone()).collect();
                        assert_eq!(listed, files, "{context}: a finished manifest lists exactly the folder's files");
                    } else {
                        drop(job); // an error returned through the job
                    }
                    model.manifest = Some(Recorded { kind, finished: ending == 0, files, input_version: version });
                }
            }
            assert_eq!(listing(&out), model.files.keys().cloned().collect::<Vec<_>>(), "{context}");
        }
    }
    assert!(steps > 1500, "{steps} steps");
}

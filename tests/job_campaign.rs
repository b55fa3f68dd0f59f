//! A seeded campaign over output folders: 400 random sequences of jobs (two kinds, one resumable)
//! that finish, fail or are killed, with every way of taking a folder (replace, resume, force),
//! user files dropped in between and inputs edited. The expected outcome of each step comes
//! from a small model of the rules written here, not from the code: a user's file is never
//! removed but by --force, a rerun removes exactly what the previous run recorded, a resume
//! refuses a changed input, and a finished folder's manifest lists exactly its files.
//!
//! A test binary of its own, not a module of tests/integration: it takes and drops folder locks
//! in-process, one step right after another, and a subprocess that another test spawns from the
//! same process holds a copy of every open file between its fork and its exec, the lock's
//! included, for long enough to fail the next step of a sequence now and then.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use talus::io::job::{Job, JobSpec, Reuse, MANIFEST};

/// Who wrote a file of the folder.
#[derive(Clone, Debug, PartialEq)]
enum Owner {
    User,
    Job,
}

/// The model's view of the manifest.
#[derive(Clone, Debug)]
struct Recorded {
    kind: usize,
    finished: bool,
    /// Whether the run recorded its files (it finished or returned an error; not if killed).
    recorded: bool,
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
        match (&self.manifest, reuse) {
            (None, Reuse::Force) => true,
            (None, _) => self.files.is_empty(),
            (Some(_), Reuse::Force) => true,
            (Some(m), _) if m.kind != kind => false,
            (Some(m), Reuse::Resume) => {
                m.input_version == self.versions[kind]
                    && (!m.recorded || self.files.keys().all(|f| m.files.contains(f)))
            }
            (Some(m), Reuse::Replace) if !m.finished && resumable => false,
            (Some(m), Reuse::Replace) => self.files.keys().all(|f| m.recorded && m.files.contains(f)),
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
            if name != MANIFEST {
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
                    let users_before: Vec<String> =
                        model.files.iter().filter(|(_, o)| **o == Owner::User).map(|(f, _)| f.clone()).collect();
                    // What taking the folder removed, by the rules.
                    match reuse {
                        Reuse::Force => model.files.clear(),
                        // Resuming a killed run adopts what its folder holds: its own files are
                        // not told from others (documented).
                        Reuse::Resume => {
                            if model.manifest.as_ref().is_some_and(|m| !m.recorded) {
                                model.files.values_mut().for_each(|o| *o = Owner::Job);
                            }
                        }
                        Reuse::Replace => {
                            let recorded = model.manifest.as_ref().map(|m| m.files.clone()).unwrap_or_default();
                            model.files.retain(|f, _| !recorded.contains(f));
                        }
                    }
                    if reuse != Reuse::Force {
                        for u in &users_before {
                            assert!(out.join(u).exists(), "{context}: the user's {u} was removed without --force");
                        }
                    }
                    let version = model.versions[kind];
                    let ending = draw.below(3);
                    let written: Vec<String> = (0..draw.below(4)).map(|i| format!("{}_{i}.csv", KINDS[kind])).collect();
                    if ending == 2 {
                        // Killed: no destructor runs, so the folder keeps the manifest written at
                        // the start (restored here after the drop that releases the lock).
                        let start = std::fs::read(out.join(MANIFEST)).unwrap();
                        let present: Vec<String> = model.files.keys().cloned().collect();
                        drop(job);
                        std::fs::write(out.join(MANIFEST), start).unwrap();
                        for f in &written {
                            talus::io::write_atomic(&out.join(f), b"1").unwrap();
                            model.files.insert(f.clone(), Owner::Job);
                        }
                        model.manifest = Some(Recorded {
                            kind,
                            finished: false,
                            recorded: false,
                            files: present,
                            input_version: version,
                        });
                    } else {
                        for f in &written {
                            talus::io::write_atomic(&out.join(f), b"1").unwrap();
                            model.files.insert(f.clone(), Owner::Job);
                        }
                        let files: Vec<String> = model.files.keys().cloned().collect();
                        if ending == 0 {
                            let manifest = job.finish().unwrap();
                            let listed: Vec<String> = manifest.outputs.iter().map(|o| o.path.clone()).collect();
                            assert_eq!(
                                listed, files,
                                "{context}: a finished manifest lists exactly the folder's files"
                            );
                        } else {
                            drop(job); // an error returned through the job
                        }
                        model.manifest = Some(Recorded {
                            kind,
                            finished: ending == 0,
                            recorded: true,
                            files,
                            input_version: version,
                        });
                    }
                }
            }
            assert_eq!(listing(&out), model.files.keys().cloned().collect::<Vec<_>>(), "{context}");
        }
    }
    assert!(steps > 1500, "{steps} steps");
}

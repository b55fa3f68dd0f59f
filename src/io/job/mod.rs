//! An output folder that belongs to one job. The job locks the folder while it runs, writes a
//! manifest (talus version, command line, SHA-256 of every input) before its first result, and
//! at the end records every file it wrote with its hash. While it runs, each file it writes is
//! named in a journal before it appears, so a killed job's files are known too. A folder is
//! taken only if every file in it is one that a talus job recorded or journaled: a rerun of the
//! same job replaces them, `--force` replaces another job's, and any other file is refused, by
//! name, even with `--force`; a resume refuses inputs that changed.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Action, Error, Result};
use crate::io::stamp::{Layout, TALUS_VERSION};
use crate::io::write_json;

mod folder;
mod manifest;

pub use manifest::{FileHash, Manifest, LAYOUT};

use folder::{entries, guard, take, unrecorded};
use manifest::{portable, read_manifest, relative_or_given};

/// The manifest's file name in a job's folder.
pub const MANIFEST: &str = "manifest.json";

/// The journal's file name in a job's folder: one line per file the running job writes, each
/// written before its file appears; removed once the manifest records them.
pub const JOURNAL: &str = ".talus-journal";

/// How many files a refusal names.
const NAMED: usize = 5;

/// Tries of a busy lock, 10 ms apart, before the folder is taken to be another job's.
const LOCK_TRIES: usize = 20;

/// How a job treats a folder that already holds files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reuse {
    /// Take an empty folder, or replace the files of a previous run of the same job.
    Replace,
    /// Continue an interrupted run of the same job, whose inputs must be unchanged.
    Resume,
    /// Replace another job's files, or an interrupted run's: only files a talus job recorded
    /// or journaled, and never in `/`, the home folder, a folder holding the current folder or
    /// a `.git`.
    Force,
}

impl Reuse {
    /// What a caller's two switches ask of a job's folder: resume it, force it, or neither
    /// (replace a previous run of the same job); both at once is refused.
    pub fn asked(job: &'static str, resume: bool, force: bool) -> Result<Reuse> {
        match (resume, force) {
            (true, true) => {
                Err(Error::argument(job, "resume", true, "resuming a run and forcing a new one exclude each other"))
            }
            (true, false) => Ok(Reuse::Resume),
            (false, true) => Ok(Reuse::Force),
            (false, false) => Ok(Reuse::Replace),
        }
    }
}

/// What a job is, for its manifest.
#[derive(Clone, Debug)]
pub struct JobSpec {
    /// The kind of job (`run`, `study`…).
    pub kind: &'static str,
    /// The main input (the experiment, the study file, the atlas folder or glob).
    pub main: PathBuf,
    /// Every file the job reads.
    pub inputs: Vec<PathBuf>,
    /// The command line, arguments after the program name.
    pub command: Vec<String>,
    /// Whether an interrupted run can be resumed (it is then kept until resumed or forced).
    pub resumable: bool,
    /// The layout of an output, from the job's kind and the output's path in its folder.
    pub layout: Describe,
}

/// Which layout an output of a job has: `(kind, path in the folder)`, None for a file without
/// one of talus's (a figure, report.md, an .osim model).
pub(crate) type Describe = fn(&str, &str) -> Option<Layout>;

/// A folder held by one job: locked until the job is dropped or finished.
#[derive(Debug)]
pub struct Job {
    dir: PathBuf,
    canonical: PathBuf,
    manifest: Manifest,
    layout: Describe,
    /// Whether the journal is closed (the manifest then records the job's files).
    closed: bool,
    _lock: File,
}

impl Job {
    /// Takes `dir` (creating it) for the job `spec`, as `reuse` allows; fails at once if another
    /// job holds it.
    pub fn open(dir: &Path, spec: &JobSpec, reuse: Reuse) -> Result<Job> {
        let (lock, canonical) = lock(dir)?;
        if reuse == Reuse::Force {
            guard(dir, &canonical)?;
        }
        let previous = read_manifest(dir)?;
        let inputs = spec.inputs.iter().map(|p| FileHash::of(p, &canonical)).collect::<Result<Vec<_>>>()?;
        for (path, h) in spec.inputs.iter().zip(&inputs) {
            if !h.path.starts_with("..") {
                return Err(folder(
                    path,
                    format!("is an input of this job and lies inside its output folder {}", dir.display()),
                    &[Action::Elsewhere],
                ));
            }
        }
        let main_input = relative_or_given(&spec.main, &canonical);
        let entries = entries(dir)?;
        let kept = match &previous {
            None if entries.is_empty() => Vec::new(),
            None => return Err(unrecorded(dir, &entries, None)),
            Some(m) => take(dir, m, &entries, spec, &main_input, reuse, &inputs)?,
        };
        let manifest = Manifest {
            schema_version: LAYOUT.version,
            talus_version: TALUS_VERSION.to_string(),
            job: spec.kind.to_string(),
            main_input,
            command: spec.command.clone(),
            inputs,
            finished: false,
            recorded: false,
            outputs: Vec::new(),
        };
        let job = Job { dir: dir.to_path_buf(), canonical, manifest, layout: spec.layout, closed: false, _lock: lock };
        job.write_manifest()?;
        job.start_journal(&kept)
    }

    /// Starts the job's journal with the files it keeps (a resumed run's), and registers it for
    /// [`journal`].
    fn start_journal(mut self, kept: &[String]) -> Result<Job> {
        let path = self.dir.join(JOURNAL);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| Error::io(&path, "cannot create", e))?;
        let lines: String = kept.iter().map(|k| format!("{k}\n")).collect();
        file.write_all(lines.as_bytes()).map_err(|e| Error::io(&path, "cannot write", e))?;
        open_jobs().push((self.canonical.clone(), file));
        self.closed = false;
        Ok(self)
    }

    /// Takes the folder of a finished job of kind `kind` to (re)write files in it (the figures
    /// of a run), after checking that every file it recorded is there, unchanged, except those
    /// under the `redrawn` prefixes.
    pub fn reopen(dir: &Path, kind: &str, redrawn: &[&str], layout: Describe) -> Result<Job> {
        let (lock, canonical) = lock(dir)?;
        let manifest = read_manifest(dir)?.ok_or_else(|| {
            folder(
                dir,
                format!("has no {MANIFEST}: it is not a folder that `talus {kind}` wrote (or it predates manifests)"),
                &[],
            )
        })?;
        if manifest.job != kind || !manifest.finished {
            return Err(folder(
                dir,
                format!(
                    "holds {} run of `talus {}`, not a finished `talus {kind}`",
                    if manifest.finished { "a" } else { "an interrupted" },
                    manifest.command.join(" ")
                ),
                &[],
            ));
        }
        manifest.verify(dir, redrawn)?;
        let kept: Vec<String> = manifest.outputs.iter().map(|o| o.path.clone()).collect();
        let job = Job { dir: dir.to_path_buf(), canonical, manifest, layout, closed: false, _lock: lock };
        job.start_journal(&kept)
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The manifest as it stands.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Records every file the job wrote (its journal's) as its outputs, marks it finished and
    /// releases the folder.
    pub fn finish(mut self) -> Result<Manifest> {
        self.record_outputs()?;
        self.manifest.finished = true;
        self.write_manifest()?;
        self.close_journal();
        Ok(self.manifest.clone())
    }

    /// The journal's files that are regular files now, with their hashes, as the outputs.
    fn record_outputs(&mut self) -> Result<()> {
        let mut names = read_journal(&self.dir);
        names.sort();
        names.dedup();
        let mut outputs = Vec::new();
        for name in names.iter().filter(|n| *n != MANIFEST && *n != JOURNAL) {
            let path = self.dir.join(name);
            if std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
                let mut h = FileHash::of(&path, &self.canonical)?;
                h.path = name.clone();
                if let Some(layout) = (self.layout)(&self.manifest.job, &h.path) {
                    h.schema = Some(layout.name.to_string());
                    h.schema_version = Some(layout.version);
                }
                outputs.push(h);
            }
        }
        self.manifest.outputs = outputs;
        self.manifest.recorded = true;
        Ok(())
    }

    /// Unregisters the journal and removes it, once the manifest records what it named.
    fn close_journal(&mut self) {
        if !self.closed {
            self.unregister();
            let _ = std::fs::remove_file(self.dir.join(JOURNAL));
            self.closed = true;
        }
    }

    /// Stops naming this process's writes into the folder in its journal.
    fn unregister(&self) {
        open_jobs().retain(|(dir, _)| dir != &self.canonical);
    }

    /// Writes the manifest through a rename, then syncs the folder, so that after a crash the
    /// folder holds the old manifest or the new one, whole.
    fn write_manifest(&self) -> Result<()> {
        write_json(&self.dir.join(MANIFEST), &self.manifest)?;
        #[cfg(unix)]
        File::open(&self.dir).and_then(|d| d.sync_all()).map_err(|e| Error::io(&self.dir, "cannot sync", e))?;
        Ok(())
    }
}

/// A job that ends without [`Job::finish`] (an error returned through it) still records the
/// files it wrote, so that a rerun can replace them; a killed job leaves its journal instead.
impl Drop for Job {
    fn drop(&mut self) {
        if self.closed {
            return;
        }
        if self.record_outputs().is_ok() && self.write_manifest().is_ok() {
            self.close_journal();
        } else {
            self.unregister();
        }
    }
}

/// The folders of the jobs open in this process, each with its journal.
static OPEN_JOBS: Mutex<Vec<(PathBuf, File)>> = Mutex::new(Vec::new());

fn open_jobs() -> std::sync::MutexGuard<'static, Vec<(PathBuf, File)>> {
    // A panic while the list was held leaves it whole: every change is one push or retain.
    OPEN_JOBS.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Names `path` in the journal of the open job whose folder holds it, before the file appears
/// there ([`crate::io::write_atomic`] calls it); nothing when no job of this process holds it.
pub(crate) fn journal(path: &Path) -> Result<()> {
    let mut open = open_jobs();
    if open.is_empty() {
        return Ok(());
    }
    let (Some(parent), Some(name)) = (path.parent(), path.file_name()) else { return Ok(()) };
    let parent = if parent.as_os_str().is_empty() { Path::new(".") } else { parent };
    let Ok(full) = std::fs::canonicalize(parent).map(|p| p.join(name)) else { return Ok(()) };
    // The deepest job folder that holds the file.
    let holder = open.iter_mut().filter(|(dir, _)| full.starts_with(dir)).max_by_key(|(dir, _)| dir.as_os_str().len());
    if let Some((dir, file)) = holder {
        let rel = full.strip_prefix(&*dir).map(portable).unwrap_or_default();
        file.write_all(format!("{rel}\n").as_bytes()).map_err(|e| Error::io(dir.join(JOURNAL), "cannot append", e))?;
    }
    Ok(())
}

/// The files a job's journal names (none without a journal).
fn read_journal(dir: &Path) -> Vec<String> {
    let bytes = std::fs::read(dir.join(JOURNAL)).unwrap_or_default();
    String::from_utf8_lossy(&bytes).lines().filter(|l| !l.is_empty()).map(str::to_string).collect()
}

fn folder(path: &Path, reason: String, actions: &'static [Action]) -> Error {
    Error::Folder { path: path.to_path_buf(), reason, actions }
}

fn canonical(path: &Path) -> Result<PathBuf> {
    std::fs::canonicalize(path).map_err(|e| Error::io(path, "cannot resolve", e))
}

/// Creates `dir` if need be and locks it (an advisory lock the system releases when the process
/// ends, so a killed job leaves no stale lock).
fn lock(dir: &Path) -> Result<(File, PathBuf)> {
    if let Ok(m) = std::fs::metadata(dir) {
        if !m.is_dir() {
            return Err(folder(dir, "is not a folder: a job writes into a folder".into(), &[Action::Elsewhere]));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create folder", e))?;
    let file = File::open(dir).map_err(|e| Error::io(dir, "cannot open folder", e))?;
    // A lock held for a moment only is not another job's: a thread of this process that forks
    // a subprocess (a test, a Python program) lends that child a copy of every open file, this
    // lock's included, until the child execs. A few tries over 0.2 s ride that out.
    let mut tries = 0;
    let locked = loop {
        match file.try_lock() {
            Err(std::fs::TryLockError::WouldBlock) if tries < LOCK_TRIES => {
                tries += 1;
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            other => break other,
        }
    };
    match locked {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let by = read_manifest(dir)
                .ok()
                .flatten()
                .map_or(String::new(), |m| format!(" (`talus {}`)", m.command.join(" ")));
            return Err(folder(dir, format!("is in use by another talus job{by}"), &[Action::Wait, Action::Elsewhere]));
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(dir, "cannot lock folder", e)),
    }
    Ok((file, canonical(dir)?))
}

#[cfg(test)]
mod tests {
    use super::folder::is_temporary;
    use super::*;
    use crate::io::write_atomic;

    /// What the refusal offers the caller.
    fn actions(e: &Error) -> &'static [Action] {
        match e {
            Error::Folder { actions, .. } => actions,
            other => panic!("not a folder refusal: {other}"),
        }
    }

    /// A temporary folder with an input `name` and the output folder `out` (not yet created).
    fn fixture(name: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let input = tmp.path().join(name);
        std::fs::write(&input, "x").unwrap();
        let out = tmp.path().join("out");
        (tmp, input, out)
    }

    fn spec(kind: &'static str, main: &Path, resumable: bool) -> JobSpec {
        JobSpec {
            kind,
            main: main.to_path_buf(),
            inputs: vec![main.to_path_buf()],
            command: vec![kind.into(), main.display().to_string()],
            resumable,
            layout: |_, _| None,
        }
    }

    #[test]
    fn a_folder_belongs_to_one_job() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b) = (tmp.path().join("a.toml"), tmp.path().join("b.toml"));
        std::fs::write(&a, "a").unwrap();
        std::fs::write(&b, "b").unwrap();
        let out = tmp.path().join("out");
        let job = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        // A second job into the same folder fails at once while the first holds it.
        let busy = Job::open(&out, &spec("run", &b, false), Reuse::Replace).unwrap_err().to_string();
        assert!(busy.contains("in use by another talus job (`talus run"), "{busy}");
        write_atomic(&out.join("sub/x.csv"), b"1").unwrap();
        let m = job.finish().unwrap();
        assert_eq!(m.outputs.len(), 1);
        assert_eq!(m.outputs[0].path, "sub/x.csv");
        assert_eq!(m.inputs[0].path, "../a.toml");
        // Another job is refused; the same job replaces exactly its files.
        let other = Job::open(&out, &spec("run", &b, false), Reuse::Replace).unwrap_err();
        assert_eq!(actions(&other), [Action::Elsewhere, Action::Force]);
        let other = other.to_string();
        assert!(other.contains("holds the results of `talus run") && !other.contains("--"), "{other}");
        let again = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        assert!(!out.join("sub").exists());
        drop(again);
        // A file no job wrote is never removed, beside a run that failed or one that finished,
        // not even by --force; a refusal names it and leaves everything in place.
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        for reuse in [Reuse::Replace, Reuse::Force] {
            let e = Job::open(&out, &spec("run", &a, false), reuse).unwrap_err();
            assert_eq!(actions(&e), [Action::Move, Action::Elsewhere]);
            let e = e.to_string();
            assert!(e.contains("did not write") && e.contains("notes.txt"), "{e}");
            assert!(out.join("notes.txt").exists());
        }
        std::fs::remove_file(out.join("notes.txt")).unwrap();
        let job = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        write_atomic(&out.join("fig/a.png"), b"1").unwrap();
        job.finish().unwrap();
        std::fs::write(out.join("later.txt"), "mine").unwrap();
        std::fs::create_dir_all(out.join("sub")).unwrap();
        std::fs::write(out.join("sub/data.csv"), "mine").unwrap();
        let foreign = Job::open(&out, &spec("run", &b, false), Reuse::Force).unwrap_err().to_string();
        assert!(foreign.contains("later.txt, sub/data.csv") && foreign.contains("did not write"), "{foreign}");
        // Another job's own files are replaced by --force, the folders they leave empty with them.
        std::fs::remove_file(out.join("later.txt")).unwrap();
        std::fs::remove_dir_all(out.join("sub")).unwrap();
        Job::open(&out, &spec("run", &b, false), Reuse::Force).unwrap().finish().unwrap();
        assert!(!out.join("fig").exists());
        // Files in a folder without a manifest are no job's: refused, at most five named.
        let bare = out.parent().unwrap().join("bare");
        for k in 0..7 {
            write_atomic(&bare.join(format!("f{k}.txt")), b"x").unwrap();
        }
        let e = Job::open(&bare, &spec("run", &a, false), Reuse::Force).unwrap_err().to_string();
        assert!(
            e.contains("no talus job wrote") && e.contains(": f0.txt, f1.txt, f2.txt, f3.txt, f4.txt, and 2 more"),
            "{e}"
        );
        assert_eq!(std::fs::read_dir(&bare).unwrap().count(), 7);
    }

    #[test]
    fn resume_refuses_a_changed_input_and_replace_an_interrupted_run() {
        let (_tmp, a, out) = fixture("study.toml");
        drop(Job::open(&out, &spec("study", &a, true), Reuse::Replace).unwrap());
        let e = Job::open(&out, &spec("study", &a, true), Reuse::Replace).unwrap_err();
        assert_eq!(actions(&e), [Action::Resume, Action::Force]);
        assert!(e.to_string().contains("interrupted"), "{e}");
        drop(Job::open(&out, &spec("study", &a, true), Reuse::Resume).unwrap());
        std::fs::write(&a, "seed = 2").unwrap();
        let e = Job::open(&out, &spec("study", &a, true), Reuse::Resume).unwrap_err();
        assert_eq!(actions(&e), [Action::Restart]);
        assert!(e.to_string().contains("study.toml: changed since the run"), "{e}");
    }

    #[test]
    fn a_job_that_returned_an_error_or_was_killed_is_replaced() {
        let (_tmp, a, out) = fixture("e.toml");
        // Dropped (an error returned through it): its files are recorded, a rerun replaces them.
        let job = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        write_atomic(&out.join("sim1.csv"), b"1").unwrap();
        drop(job);
        assert!(!out.join(JOURNAL).exists());
        let again = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        assert!(!out.join("sim1.csv").exists());
        // Killed (no destructor runs): the folder keeps the manifest of the start and the
        // journal, which names the files written since; a rerun replaces those, and refuses a
        // file dropped in after the kill.
        write_atomic(&out.join("sub/sim2.csv"), b"2").unwrap();
        let (start, journal) = (std::fs::read(out.join(MANIFEST)).unwrap(), std::fs::read(out.join(JOURNAL)).unwrap());
        drop(again);
        std::fs::write(out.join(MANIFEST), &start).unwrap();
        std::fs::write(out.join(JOURNAL), &journal).unwrap();
        assert_eq!(String::from_utf8_lossy(&journal), "sub/sim2.csv\n");
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap_err().to_string();
        assert!(e.contains("did not write") && e.contains("notes.txt"), "{e}");
        assert!(out.join("sub/sim2.csv").exists());
        std::fs::remove_file(out.join("notes.txt")).unwrap();
        Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap().finish().unwrap();
        assert!(!out.join("sub").exists());
    }

    #[test]
    fn reopen_checks_every_recorded_file() {
        let (_tmp, a, out) = fixture("e.toml");
        let job = Job::open(&out, &spec("run", &a, false), Reuse::Replace).unwrap();
        write_atomic(&out.join("sim.csv"), b"1\n2\n").unwrap();
        job.finish().unwrap();
        drop(Job::reopen(&out, "run", &[], |_, _| None).unwrap());
        std::fs::write(out.join("sim.csv"), b"1\n").unwrap();
        let e = Job::reopen(&out, "run", &[], |_, _| None).unwrap_err().to_string();
        assert!(e.contains("sim.csv: changed since `talus run") && e.contains("4 bytes then, 2 now"), "{e}");
        assert!(Job::reopen(&out, "run", &["sim"], |_, _| None).is_ok());
        assert!(Job::reopen(&out, "study", &[], |_, _| None)
            .unwrap_err()
            .to_string()
            .contains("not a finished `talus study`"));
    }

    #[test]
    fn inputs_inside_the_folder_and_force_on_the_current_folder_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        let a = out.join("atlas.toml");
        std::fs::write(&a, "x").unwrap();
        let e = Job::open(&out, &spec("identify", &a, false), Reuse::Force).unwrap_err().to_string();
        assert!(e.contains("is an input of this job and lies inside"), "{e}");
        assert!(a.exists());
        let file = tmp.path().join("plain");
        std::fs::write(&file, "x").unwrap();
        let b = tmp.path().join("b.toml");
        std::fs::write(&b, "b").unwrap();
        assert!(Job::open(&file, &spec("run", &b, false), Reuse::Replace)
            .unwrap_err()
            .to_string()
            .contains("not a folder"));
    }

    #[test]
    fn temporary_names() {
        assert!(is_temporary(".fitted.json.tmp1234"));
        assert!(is_temporary(".fig.tmp99.png"));
        assert!(!is_temporary("fitted.json"));
        assert!(!is_temporary(".x.tmp"));
    }
}

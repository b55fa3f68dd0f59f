//! The bad-input corpus: every file of tests/corpus/ is one case run against the `talus`
//! binary (bad files, impossible values, overflow, special files, stale folders, concurrency,
//! kill and resume). Each case states the command, the exit status, the text the error must
//! contain (the file, field and value it names) and the files that must survive untouched. No
//! case may panic. `TALUS_CORPUS=NAME` runs the cases whose path contains NAME;
//! `TALUS_CORPUS_BIN=PATH` runs them against another build of talus.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

const REPO: &str = env!("CARGO_MANIFEST_DIR");

/// One case file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    /// malformed, impossible, overflow, special, stale, concurrency or resume.
    class: String,
    /// The `talus` arguments; `{repo}` is the repository.
    args: Vec<String>,
    /// Expected exit status.
    #[serde(default = "one")]
    exit: i32,
    /// Texts the standard error must contain.
    #[serde(default)]
    stderr: Vec<String>,
    /// Texts the standard output must contain.
    #[serde(default)]
    stdout: Vec<String>,
    /// Files of the case's folder, by name.
    #[serde(default)]
    files: BTreeMap<String, FileSpec>,
    /// Steps before the command, in order.
    #[serde(default)]
    setup: Vec<Step>,
    /// Files that must be byte-identical after the command.
    #[serde(default)]
    unchanged: Vec<String>,
    /// Files (or folders) that must not exist after the command.
    #[serde(default)]
    absent: Vec<String>,
    /// Files that must exist after the command.
    #[serde(default)]
    present: Vec<String>,
    /// Pairs of files that must be byte-identical after the command.
    #[serde(default)]
    same: Vec<[String; 2]>,
}

fn one() -> i32 {
    1
}

/// A file of the case: a repository file (edited) or literal text.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    /// A file of the repository to start from.
    from: Option<String>,
    /// Or the file's text.
    text: Option<String>,
    /// Or its bytes, in hexadecimal.
    hex: Option<String>,
    /// Replacements [old, new], each of which must match.
    #[serde(default)]
    replace: Vec<[String; 2]>,
    /// Keep only the first this many bytes.
    truncate: Option<usize>,
}

/// A step before the command.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Step {
    /// Run `talus` with these arguments and expect `exit`.
    run: Option<Vec<String>>,
    #[serde(default)]
    exit: i32,
    /// Start `talus` with these arguments, wait for `wait_for` to exist, and leave it running
    /// during the command (killed after).
    spawn: Option<Vec<String>>,
    wait_for: Option<String>,
    /// Start `talus` with these arguments and kill it (SIGKILL) once `lines_in` has `lines` lines.
    kill: Option<Vec<String>>,
    lines_in: Option<String>,
    lines: Option<usize>,
    /// Make a FIFO, a symlink [link, target], a folder.
    fifo: Option<String>,
    symlink: Option<[String; 2]>,
    mkdir: Option<String>,
    /// Edit a file: [path, old, new].
    edit: Option<[String; 3]>,
    /// Write a file: [path, text].
    write: Option<[String; 2]>,
    /// Copy a file: [from, to].
    copy: Option<[String; 2]>,
    /// Cut the last bytes of a file: [path, bytes] (a write interrupted mid-line).
    chop: Option<(String, usize)>,
}

fn expand(text: &str) -> String {
    text.replace("{repo}", REPO)
}

/// The binary under test: this build's, or `TALUS_CORPUS_BIN` (to measure another build).
fn talus(dir: &Path, args: &[String]) -> Command {
    let bin = std::env::var_os("TALUS_CORPUS_BIN").unwrap_or_else(|| env!("CARGO_BIN_EXE_talus").into());
    let mut c = Command::new(bin);
    c.args(args.iter().map(|a| expand(a))).current_dir(dir).stdin(Stdio::null());
    c
}

/// Longest a command of a case may take.
const TIMEOUT: Duration = Duration::from_secs(60);

/// Runs a command to its end, killing it after [`TIMEOUT`] (Err then).
fn output(mut command: Command) -> Result<Output, String> {
    let mut child = command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().map_err(|e| e.to_string())?;
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let out = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut out, &mut b).map(|_| b)
    });
    let err = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut err, &mut b).map(|_| b)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("TIMEOUT: {command:?} ran for more than {TIMEOUT:?}"));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    Ok(Output {
        status,
        stdout: out.join().unwrap().unwrap_or_default(),
        stderr: err.join().unwrap().unwrap_or_default(),
    })
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool, child: &mut Child) -> Result<(), String> {
    let start = Instant::now();
    while !done() {
        if let Ok(Some(status)) = child.try_wait() {
            return Err(format!("the background job ended ({status}) before {what}"));
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("TIMEOUT waiting for {what}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

fn lines(path: &Path) -> usize {
    std::fs::read(path).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

fn materialize(dir: &Path, name: &str, spec: &FileSpec) -> Result<(), String> {
    let mut bytes = match (&spec.from, &spec.text, &spec.hex) {
        (Some(from), None, None) => std::fs::read(Path::new(REPO).join(from)).map_err(|e| format!("{from}: {e}"))?,
        (None, Some(text), None) => expand(text).into_bytes(),
        (None, None, Some(hex)) => (0..hex.len() / 2)
            .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map_err(|e| format!("file {name}: {e}")))
            .collect::<Result<_, _>>()?,
        _ => return Err(format!("file {name}: give one of `from`, `text` or `hex`")),
    };
    for [old, new] in &spec.replace {
        let text = String::from_utf8(bytes).map_err(|_| format!("file {name}: replace needs text"))?;
        let old = expand(old);
        if !text.contains(old.as_str()) {
            return Err(format!("file {name}: {old:?} does not occur"));
        }
        bytes = text.replace(old.as_str(), &expand(new)).into_bytes();
    }
    if let Some(n) = spec.truncate {
        bytes.truncate(n);
    }
    let path = dir.join(name);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).map_err(|e| e.to_string())
}

fn setup(dir: &Path, step: &Step, background: &mut Vec<Child>) -> Result<(), String> {
    if let Some(args) = &step.run {
        let o = output(talus(dir, args))?;
        if o.status.code() != Some(step.exit) {
            return Err(format!("setup {args:?} exited {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr)));
        }
    }
    if let Some(args) = &step.spawn {
        let file = dir.join(step.wait_for.as_ref().ok_or("spawn needs wait_for")?);
        let mut child = talus(dir, args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let waited = wait_until(&file.display().to_string(), || file.exists(), &mut child);
        background.push(child);
        waited?;
    }
    if let Some(args) = &step.kill {
        let file = dir.join(step.lines_in.as_ref().ok_or("kill needs lines_in")?);
        let n = step.lines.ok_or("kill needs lines")?;
        let mut child = talus(dir, args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let waited = wait_until(&format!("{} lines in {}", n, file.display()), || lines(&file) >= n, &mut child);
        let _ = child.kill();
        let _ = child.wait();
        waited?;
    }
    if let Some(f) = &step.fifo {
        let path = dir.join(f);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let ok = Command::new("mkfifo").arg(&path).status().map_err(|e| e.to_string())?.success();
        if !ok {
            return Err(format!("mkfifo {}", path.display()));
        }
    }
    if let Some([link, target]) = &step.symlink {
        let path = dir.join(link);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::os::unix::fs::symlink(target, path).map_err(|e| e.to_string())?;
    }
    if let Some(d) = &step.mkdir {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    if let Some([file, old, new]) = &step.edit {
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if !text.contains(old.as_str()) {
            return Err(format!("edit {file}: {old:?} does not occur"));
        }
        std::fs::write(&path, text.replace(old.as_str(), new)).unwrap();
    }
    if let Some((file, n)) = &step.chop {
        let path = dir.join(file);
        let mut bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        bytes.truncate(bytes.len().saturating_sub(*n));
        std::fs::write(&path, bytes).unwrap();
    }
    if let Some([from, to]) = &step.copy {
        std::fs::copy(dir.join(from), dir.join(to)).map_err(|e| format!("copy {from} to {to}: {e}"))?;
    }
    if let Some([file, text]) = &step.write {
        let path = dir.join(file);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, expand(text)).unwrap();
    }
    Ok(())
}

/// A case's class and the command's output, or what went wrong.
type Outcome = Result<(String, Output), String>;

/// Runs one case.
fn run(path: &Path) -> Outcome {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let case: Case = toml::from_str(&text).map_err(|e| format!("case file: {e}"))?;
    let classes = ["malformed", "impossible", "overflow", "special", "stale", "concurrency", "resume"];
    if !classes.contains(&case.class.as_str()) {
        return Err(format!("class {:?} is none of {classes:?}", case.class));
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for (name, spec) in &case.files {
        materialize(dir, name, spec)?;
    }
    let mut background = Vec::new();
    let stop = |background: Vec<Child>| {
        for mut child in background {
            let _ = child.kill();
            let _ = child.wait();
        }
    };
    for step in &case.setup {
        if let Err(e) = setup(dir, step, &mut background) {
            stop(background);
            return Err(format!("setup: {e}"));
        }
    }
    let before: Vec<Option<Vec<u8>>> = case.unchanged.iter().map(|f| std::fs::read(dir.join(f)).ok()).collect();
    let output = output(talus(dir, &case.args));
    stop(background);
    let output = output?;
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let mut problems = Vec::new();
    if stderr.contains("panicked") || output.status.code() == Some(101) {
        problems.push("PANIC".to_string());
    }
    if output.status.code() != Some(case.exit) {
        problems.push(format!("exit {:?}, expected {}", output.status.code(), case.exit));
    }
    if case.exit != 0 && !stderr.starts_with("error: ") {
        problems.push("the error does not start with `error: `".into());
    }
    // A case built by editing a bundled file must fail for the reason it states, not because the
    // edit broke the file's syntax.
    if case.class != "malformed" && (stderr.contains("TOML parse error") || stderr.contains("duplicate key")) {
        problems.push("a parse error in a case that is not about malformed files".into());
    }
    if std::env::var_os("TALUS_CORPUS_SHOW").is_some() {
        eprintln!("{}: {}", path.display(), stderr.lines().next().unwrap_or(""));
    }
    for want in &case.stderr {
        if !stderr.contains(&expand(want)) {
            problems.push(format!("stderr lacks {want:?}"));
        }
    }
    for want in &case.stdout {
        if !stdout.contains(&expand(want)) {
            problems.push(format!("stdout lacks {want:?}"));
        }
    }
    for (f, then) in case.unchanged.iter().zip(before) {
        if std::fs::read(dir.join(f)).ok() != then {
            problems.push(format!("{f} changed"));
        }
    }
    for f in &case.absent {
        if std::fs::symlink_metadata(dir.join(f)).is_ok() {
            problems.push(format!("{f} exists"));
        }
    }
    for f in &case.present {
        if std::fs::symlink_metadata(dir.join(f)).is_err() {
            problems.push(format!("{f} is missing"));
        }
    }
    for [a, b] in &case.same {
        if std::fs::read(dir.join(a)).ok() != std::fs::read(dir.join(b)).ok() {
            problems.push(format!("{a} and {b} differ"));
        }
    }
    if problems.is_empty() {
        Ok((case.class, output))
    } else {
        Err(format!(
            "{}\n--- stderr:\n{stderr}--- stdout (head):\n{}",
            problems.join("; "),
            &stdout[..stdout.len().min(600)]
        ))
    }
}

fn cases(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            cases(&path, out);
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
}

#[test]
fn every_case_of_the_corpus_fails_as_it_states() {
    let mut all = Vec::new();
    cases(&Path::new(REPO).join("tests/corpus"), &mut all);
    all.sort();
    let filter = std::env::var("TALUS_CORPUS").unwrap_or_default();
    all.retain(|p| p.to_string_lossy().contains(&filter));
    assert!(!filter.is_empty() || all.len() >= 150, "the corpus has {} cases", all.len());
    let results: Vec<(PathBuf, Outcome)> = std::thread::scope(|s| {
        let chunks: Vec<Vec<PathBuf>> = (0..2).map(|k| all.iter().skip(k).step_by(2).cloned().collect()).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| s.spawn(move || chunk.into_iter().map(|p| (p.clone(), run(&p))).collect::<Vec<_>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let mut by_class: BTreeMap<String, usize> = BTreeMap::new();
    let mut failed = Vec::new();
    for (path, r) in &results {
        let name = path.strip_prefix(REPO).unwrap().display().to_string();
        match r {
            Ok((class, _)) => *by_class.entry(class.clone()).or_default() += 1,
            Err(e) => failed.push(format!("{name}: {e}")),
        }
    }
    println!("corpus: {} cases passed by class {by_class:?}", results.len() - failed.len());
    assert!(failed.is_empty(), "{} of {} cases failed:\n\n{}", failed.len(), results.len(), failed.join("\n\n"));
}

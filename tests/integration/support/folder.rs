//! What a job's folder holds, for comparing two runs.

use std::collections::BTreeMap;
use std::path::Path;

/// SHA-256 of every file under `dir` but its manifest (which holds the command line).
pub fn hashes(dir: &Path) -> BTreeMap<String, String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                walk(base, &path, out);
            } else if path.file_name().unwrap() != "manifest.json" {
                let name = path.strip_prefix(base).unwrap().display().to_string();
                out.insert(name, talus::io::sha256_hex(&std::fs::read(&path).unwrap()));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

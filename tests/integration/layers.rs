//! The layer rule of lib.rs: every module of src/ imports only layers below its own (and itself).
//! Read from the source text, so an upward `crate::` path anywhere, tests included, fails here.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The layers, bottom first; modules on one line are siblings and must not import each other.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["io"],
    &["geometry", "solver"],
    &["model", "equilibrium", "certify"],
    &["targets"],
    &["calibration"],
    &["statics", "spatial"],
    &["experiment"],
    &["studies", "identify"],
    &["formats"],
    &["report"],
    &["jobs"],
];

fn rank(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level modules a source text names through `crate::`, comments left out.
fn imports(text: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for line in text.lines().map(str::trim_start).filter(|l| !l.starts_with("//")) {
        let code = line.split("//").next().unwrap_or("");
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                let group = group.split('}').next().unwrap_or("");
                found.extend(group.split(',').filter_map(|p| p.trim().split("::").next()).map(String::from));
            } else {
                let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                found.insert(name);
            }
        }
    }
    found.retain(|m| !m.is_empty() && m.chars().next().is_some_and(|c| c.is_lowercase()));
    found
}

/// Every import of a module from its own layer, a sibling or a layer above; `sources` are
/// (path relative to src/, text).
fn violations(sources: &[(PathBuf, String)]) -> Vec<String> {
    let mut found = Vec::new();
    for (relative, text) in sources {
        let module = relative.iter().next().unwrap().to_string_lossy().trim_end_matches(".rs").to_string();
        if module == "main" || module == "lib" {
            continue;
        }
        let Some(own) = rank(&module) else {
            found.push(format!("src/{module} is in no layer of this test and lib.rs"));
            continue;
        };
        for import in imports(text) {
            match rank(&import) {
                _ if import == module => {}
                Some(r) if r < own => {}
                _ => found.push(format!("{}: {module} imports {import}", relative.display())),
            }
        }
    }
    found
}

#[test]
fn every_module_imports_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let sources: Vec<(PathBuf, String)> = all
        .iter()
        .map(|f| (f.strip_prefix(&src).unwrap().to_path_buf(), std::fs::read_to_string(f).unwrap()))
        .collect();
    assert!(sources.len() > 40, "read {} files", sources.len());
    let found = violations(&sources);
    assert!(found.is_empty(), "upward or sideways imports:\n{}", found.join("\n"));
}

#[test]
fn the_reader_finds_paths_groups_and_skips_comments() {
    let text = "use crate::a::b;\nuse crate::{c::D, e};\n// crate::f\nlet x = crate::g::h(); // crate::i\n";
    let found: Vec<String> = imports(text).into_iter().collect();
    assert_eq!(found, ["a", "c", "e", "g"]);
}

#[test]
fn upward_sideways_and_unknown_imports_are_caught_downward_ones_pass() {
    let source = |path: &str, text: &str| (PathBuf::from(path), text.to_string());
    let sources = [
        source("statics/sweep.rs", "use crate::model::law::Law;\nuse crate::studies::Study;"),
        source("identify/mod.rs", "use crate::studies::pattern;"),
        source("formats/mod.rs", "use crate::studies::StudySummary;\nuse crate::formats::tables;"),
        source("extra.rs", "use crate::error::Error;"),
        source("main.rs", "use crate::report::text;"),
    ];
    assert_eq!(
        violations(&sources),
        [
            "statics/sweep.rs: statics imports studies",
            "identify/mod.rs: identify imports studies",
            "src/extra is in no layer of this test and lib.rs"
        ]
    );
}

/// The sibling files a file of a module folder names through `super::` (and `crate::MODULE::`),
/// in its code before `#[cfg(test)]`: `module` is the folder, `text` the file.
fn sibling_imports(module: &str, text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut found = BTreeSet::new();
    for line in code.lines().map(str::trim_start).filter(|l| !l.starts_with("//")) {
        let code = line.split("//").next().unwrap_or("");
        let own = format!("crate::{module}::");
        for prefix in ["super::", own.as_str()] {
            for (i, _) in code.match_indices(prefix) {
                let rest = &code[i + prefix.len()..];
                if rest.starts_with("super::") {
                    continue;
                }
                let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !name.is_empty() && name.chars().next().is_some_and(|c| c.is_lowercase()) {
                    found.insert(name);
                }
            }
        }
    }
    found
}

/// A cycle in the graph `edges` (file → files it imports), as the files along it, if any.
fn cycle(edges: &std::collections::BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        edges: &std::collections::BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == node) {
            return Some(path[at..].iter().cloned().chain([node.to_string()]).collect());
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in edges.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    edges.keys().find_map(|k| visit(k, edges, &mut Vec::new(), &mut done))
}

/// Within a module folder, the files import each other one way: no circle (the statics had
/// angle → equilibrium → bracket → angle, through the types of a solve's outcome).
#[test]
fn no_module_folder_has_an_import_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for entry in std::fs::read_dir(&src).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        let module = dir.file_name().unwrap().to_string_lossy().into_owned();
        let mut edges = std::collections::BTreeMap::new();
        for file in std::fs::read_dir(&dir).unwrap() {
            let path = file.unwrap().path();
            let Some(stem) = path.file_stem().map(|s| s.to_string_lossy().into_owned()) else { continue };
            if path.extension().is_none_or(|e| e != "rs") || stem == "mod" {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            edges.insert(stem.clone(), sibling_imports(&module, &text).into_iter().filter(|s| *s != stem).collect());
        }
        assert_eq!(cycle(&edges), None, "src/{module}: an import circle");
    }
}

#[test]
fn the_circle_finder_finds_a_circle_and_passes_a_chain() {
    let graph = |pairs: &[(&str, &[&str])]| {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.iter().map(|s| s.to_string()).collect::<BTreeSet<String>>()))
            .collect::<std::collections::BTreeMap<_, _>>()
    };
    let circle = graph(&[("angle", &["equilibrium"]), ("bracket", &["angle"]), ("equilibrium", &["bracket"])]);
    assert_eq!(cycle(&circle).unwrap(), ["angle", "equilibrium", "bracket", "angle"]);
    let chain = graph(&[("angle", &["outcome"]), ("bracket", &["angle", "outcome"]), ("equilibrium", &["bracket"])]);
    assert_eq!(cycle(&chain), None);
    let text = "use super::outcome::FailureReason;\nlet s = crate::statics::bracket::bracket();\n// super::x\n#[cfg(test)]\nuse super::sweep;";
    assert_eq!(sibling_imports("statics", text).into_iter().collect::<Vec<_>>(), ["bracket", "outcome"]);
}

//! Parameter patterns such as `*.tfs.*`, `PTT.tfs.y` or `medial.tcs_radius`: `*` matches any
//! text within one dot-separated segment; a pattern names every atlas number it matches.
//!
//! Hand-written, not globset or glob: `*` stops at a dot, where both crates' wildcards stop at a
//! path separator, and a pattern is matched once per file read against the bundled atlas's 74
//! names; globset would bring 5 crates new to talus (aho-corasick, bstr, log, regex-automata and
//! itself), glob 1 (measured with cargo tree, 2026-12-23).

use std::path::Path;

use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::geometry::parameter::ParameterPath;

/// Every parameter path of an atlas, in atlas order.
pub fn all_parameters(atlas: &Atlas) -> Vec<String> {
    let mut out = Vec::new();
    for l in &atlas.ligaments {
        for f in ["tfs", "tcs"] {
            out.extend(["x", "y", "z"].map(|a| format!("{}.{f}.{a}", l.name)));
        }
        out.extend([format!("{}.A", l.name), format!("{}.B", l.name), format!("{}.reference_strain", l.name)]);
    }
    for c in &atlas.contacts {
        for f in ["tfs_center", "tcs_center"] {
            out.extend(["x", "y", "z"].map(|a| format!("{}.{f}.{a}", c.name)));
        }
        out.extend(["tfs_radius", "tcs_radius", "E", "nu"].map(|f| format!("{}.{f}", c.name)));
    }
    out
}

/// Whether a segment matches a pattern segment with `*` wildcards.
fn segment_matches(pattern: &str, text: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == text;
    }
    let mut rest = text;
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            let Some(r) = rest.strip_prefix(part) else { return false };
            rest = r;
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            match rest.find(part) {
                Some(k) => rest = &rest[k + part.len()..],
                None => return false,
            }
        }
    }
    true
}

/// Whether a parameter path matches a pattern.
pub fn matches(pattern: &str, path: &str) -> bool {
    let (p, t): (Vec<&str>, Vec<&str>) = (pattern.split('.').collect(), path.split('.').collect());
    p.len() == t.len() && p.iter().zip(&t).all(|(a, b)| segment_matches(a, b))
}

/// The parameters a list of patterns names, each once, in atlas order; a pattern that matches
/// nothing is an error naming it.
pub fn expand(patterns: &[String], atlas: &Atlas, file: &Path) -> Result<Vec<(ParameterPath, usize)>> {
    let all = all_parameters(atlas);
    let mut chosen: Vec<(String, usize)> = Vec::new();
    for (k, pattern) in patterns.iter().enumerate() {
        let hits: Vec<&String> = all.iter().filter(|p| matches(pattern, p)).collect();
        if hits.is_empty() {
            return Err(Error::Invalid {
                path: file.to_path_buf(),
                entry: format!("parameter[{k}]"),
                field: "pattern".into(),
                value: format!("{pattern:?}"),
                reason: "matches no parameter of the atlas".into(),
            });
        }
        for h in hits {
            if !chosen.iter().any(|(c, _)| c == h) {
                chosen.push((h.clone(), k));
            }
        }
    }
    chosen.sort_by_key(|(c, _)| all.iter().position(|p| p == c));
    Ok(chosen.into_iter().map(|(c, k)| (c.parse().expect("generated paths parse"), k)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_match_within_a_segment() {
        assert!(matches("*.tfs.*", "PTT.tfs.y"));
        assert!(!matches("*.tfs.*", "PTT.tcs.y"));
        assert!(!matches("*.tfs.*", "medial.tfs_center.x"));
        assert!(matches("*.tfs_*.x", "medial.tfs_center.x"));
        assert!(matches("P*.A", "PTF.A") && matches("P*.A", "PTT.A") && !matches("P*.A", "ATT.A"));
        assert!(matches("medial.tcs_radius", "medial.tcs_radius"));
    }
}

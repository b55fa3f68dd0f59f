//! The paper's experiment with the law as printed (F = A exp(Bε − 1), a jump to A/e at slack):
//! simulation #1's first plantarflexion load and one load of #3 have no pose that balances
//! them. Shared by tests/integration/statics.rs and tests/integration/studies.rs.

use std::path::{Path, PathBuf};

/// Writes that experiment into `dir` (its atlas paths made absolute) and returns its path.
pub fn literal_experiment(dir: &Path) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("experiments/paper.toml"))
        .unwrap()
        .replace("law = \"funk\"", "law = \"literal\"")
        // The atlas these expectations were written on.
        .replace("borucka2019-plausible.toml", "borucka2019-identified.toml")
        .replace("../atlas_geometry/", &format!("{}/", root.join("atlas_geometry").display()));
    let path = dir.join("literal.toml");
    std::fs::write(&path, text).unwrap();
    path
}

//! The solver against independent references: all 54 NIST StRD runs and the MGH problems.

use std::path::PathBuf;

use talus::certify::{self, mgh, nist};

/// The bundled copies (data/nist-strd/), or those of `TALUS_NIST_DIR`.
fn nist_dir() -> Option<PathBuf> {
    std::env::var_os("TALUS_NIST_DIR").map(PathBuf::from)
}

#[test]
fn the_bundled_nist_files_are_the_originals() {
    use sha2::{Digest, Sha256};
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/nist-strd");
    let sums = std::fs::read_to_string(dir.join("SHA256SUMS")).unwrap();
    let mut checked = 0;
    for line in sums.lines() {
        let (sum, name) = line.split_once("  ").unwrap();
        let digest = Sha256::digest(std::fs::read(dir.join(name)).unwrap());
        let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, sum, "{name}");
        checked += 1;
    }
    assert_eq!(checked, 27);
    assert_eq!(nist::DATASETS.len(), 27);
    for name in nist::DATASETS {
        assert_eq!(
            nist::Dataset::bundled(name).unwrap(),
            nist::Dataset::from_file(&dir.join(format!("{name}.dat"))).unwrap()
        );
    }
}

#[test]
fn every_nist_run_meets_the_thresholds() {
    let dir = nist_dir();
    let rows = certify::run_nist(dir.as_deref()).unwrap();
    assert_eq!(rows.len(), 54);
    let mut failures = Vec::new();
    for r in &rows {
        if !certify::nist_passes(r) {
            failures.push(format!("{r:?}"));
        }
        // Only Lanczos1's RSS is exempt from LRE grading.
        assert_eq!(r.lre_rss.is_none(), r.dataset == "Lanczos1", "{}", r.dataset);
    }
    assert!(failures.is_empty(), "below thresholds:\n{}", failures.join("\n"));
    // Lanczos1 still reaches the certified RSS to its resolution in doubles.
    for r in rows.iter().filter(|r| r.dataset == "Lanczos1") {
        assert!((r.rss / 1.4307867721e-25 - 1.0).abs() < 0.01, "Lanczos1 RSS {}", r.rss);
    }
}

#[test]
fn nist_parser_reads_the_original_layout() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/nist-strd");
    let d = nist::Dataset::from_file(&data.join("Nelson.dat")).unwrap();
    assert_eq!((d.y.len(), d.x[0].len(), d.certified.len()), (128, 2, 3));
    assert!((d.y[0] - 15f64.ln()).abs() < 1e-15, "Nelson fits log(y)");
    let d = nist::Dataset::bundled("Misra1a").unwrap();
    assert_eq!(d.starts, [vec![500.0, 1e-4], vec![250.0, 5e-4]]);
    assert_eq!((d.certified_rss, d.certified_sd[0]), (1.2455138894e-01, 2.7070075241e+00));
    assert_eq!(nist::lre(1.0000001, 1.0).round(), 7.0);
    assert_eq!(nist::lre(1.0, 1.0), 11.0);
    let e = nist::Dataset::from_file(&data.join("Missing.dat")).unwrap_err();
    assert!(e.to_string().contains("Missing.dat"), "{e}");
    assert!(nist::Dataset::bundled("Missing").is_err());
}

#[test]
fn every_mgh_problem_reaches_its_published_minimum() {
    for p in mgh::problems() {
        let r = mgh::certify(&p, nist::certification_solver()).unwrap();
        assert!(r.reached && r.termination.converged(), "{r:?}");
        if let Some(l) = r.min_lre_x {
            assert!(l >= 5.0, "{}: x to {l} digits", r.name);
        }
    }
}

#[test]
fn bard_from_far_away_stops_cleanly() {
    // MGH: Bard and Kowalik–Osborne from 100·x0 can run off to infinity; the solver must stop
    // with a status, not panic or loop.
    for number in [8, 15] {
        let mut p = mgh::problems().into_iter().find(|p| p.number == number).unwrap();
        p.x0.iter_mut().for_each(|x| *x *= 100.0);
        let solver = nist::certification_solver().with_max_evaluations(2000).unwrap();
        let r = mgh::certify(&p, solver).unwrap();
        assert!(r.evaluations <= 2001, "{r:?}");
    }
}

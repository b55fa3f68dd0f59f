//! talus's LM against the `levenberg-marquardt` crate (a MINPACK port) on the NIST datasets and
//! the ligament fits: the same minima wherever the crate converges to the certified values.

use crate::support::lm_crate;

use std::path::PathBuf;

use nalgebra::DVector;
use talus::certify::nist::{certification_solver, certify, lre, Dataset, NistProblem, DATASETS};
use talus::geometry::atlas::Atlas;
use talus::solver::dual::AutoDiff;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn same_minima_as_the_minpack_port_on_nist() {
    let mut both = 0;
    for name in DATASETS {
        let data = Dataset::bundled(name).unwrap();
        for start in [1, 2] {
            let ours = certify(&data, start, certification_solver()).unwrap();
            let theirs =
                lm_crate::solve(AutoDiff(NistProblem(&data)), DVector::from_vec(data.starts[start - 1].clone()), 1e-15);
            let theirs_lre = theirs.x.iter().zip(&data.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
            if theirs_lre >= 6.0 {
                both += 1;
                // Both at the certified minimum: they agree to at least 6 digits with each other.
                assert!(
                    ours.min_lre_params >= 6.0,
                    "{name} start {start}: talus {} digits, crate {theirs_lre}",
                    ours.min_lre_params
                );
            }
        }
    }
    // The crate (MINPACK's step bound 100) certifies most runs; talus certifies all 54.
    assert!(both >= 45, "the crate certified only {both} runs");
}

#[test]
fn same_ligament_fits_as_the_minpack_port() {
    let atlas = Atlas::from_file(root().join("atlas_geometry/borucka2019.toml")).unwrap();
    // LM on (A, B) as lmder runs it, and LM on B with A projected out (the default).
    for separable in [false, true] {
        for (fit, problem, start) in lm_crate::ligament_problems(&atlas, separable) {
            let fit = &fit;
            let theirs = lm_crate::solve(problem, start, 1e-15);
            let name = format!("{} (separable {separable})", fit.name);
            assert!((theirs.x[0] - fit.a).abs() <= 1e-9 * fit.a, "{name}: A {} vs {}", theirs.x[0], fit.a);
            assert!((theirs.x[1] - fit.b).abs() <= 1e-9 * fit.b, "{name}: B {} vs {}", theirs.x[1], fit.b);
            if !separable {
                // Same algorithm, same path: evaluation counts within two of each other.
                assert!(
                    theirs.evaluations.abs_diff(fit.evaluations as usize) <= 2,
                    "{name}: {} vs {}",
                    theirs.evaluations,
                    fit.evaluations
                );
            }
        }
    }
}

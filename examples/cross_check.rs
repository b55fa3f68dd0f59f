//! Iteration counts of talus's LM and the `levenberg-marquardt` crate (a MINPACK port) side by
//! side on the NIST datasets and the ligament fits:
//! `cargo run --release --example cross_check [NIST_DIR]` (the bundled datasets by default).

#[path = "../tests/integration/support/lm_crate.rs"]
mod lm_crate;

use nalgebra::DVector;
use talus::certify::nist::{certification_solver, certify, lre, Dataset, NistProblem, DATASETS};
use talus::geometry::atlas::Atlas;
use talus::solver::dual::AutoDiff;

fn main() {
    let dir = std::env::args().nth(1);
    println!(
        "{:<9} {:>5} | {:>11} {:>11} {:>9} | {:>11} {:>9} | {:>9}",
        "problem", "start", "talus evals", "(bound 100)", "LRE", "crate evals", "LRE", "agree"
    );
    for name in DATASETS {
        let data = match &dir {
            Some(dir) => Dataset::from_file(&std::path::Path::new(dir).join(format!("{name}.dat"))),
            None => Dataset::bundled(name),
        }
        .expect("dataset");
        for start in [1, 2] {
            let ours = certify(&data, start, certification_solver()).expect("talus");
            let ours100 =
                certify(&data, start, certification_solver().with_step_bound(100.0).expect("valid")).expect("talus");
            let theirs =
                lm_crate::solve(AutoDiff(NistProblem(&data)), DVector::from_vec(data.starts[start - 1].clone()), 1e-15);
            let theirs_lre = theirs.x.iter().zip(&data.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
            let agree = if ours.min_lre_params >= 6.0 && theirs_lre >= 6.0 { "same min" } else { "differ" };
            println!(
                "{:<9} {:>5} | {:>11} {:>11} {:>9.1} | {:>11} {:>9.1} | {:>9}",
                name,
                start,
                ours.evaluations,
                ours100.evaluations,
                ours.min_lre_params,
                theirs.evaluations,
                theirs_lre,
                agree
            );
        }
    }
    let atlas = Atlas::from_file(std::path::Path::new("atlas_geometry/borucka2019.toml")).expect("atlas");
    for (fit, problem, start) in lm_crate::ligament_problems(&atlas, false) {
        let fit = &fit;
        let theirs = lm_crate::solve(problem, start, 1e-15);
        let digits = lre(theirs.x[0], fit.a).min(lre(theirs.x[1], fit.b));
        println!(
            "{:<9} {:>5} | {:>11} {:>11} {:>9} | {:>11} {:>9.1} | {:>9}",
            fit.name,
            "-",
            fit.evaluations,
            "",
            "",
            theirs.evaluations,
            digits,
            if digits >= 9.0 { "same min" } else { "differ" }
        );
    }
}

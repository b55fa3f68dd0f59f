//! The convergence of talus's Sobol estimators on two functions with analytic indices, the
//! Ishigami function (a = 7, b = 0.1) and Sobol's g-function (a = 0, 1, 4.5, 9, 99, 99), at
//! N = 256 … 8192, with quasi-random (scrambled Sobol) against pseudo-random base points.
//!
//! Prints, per function, sequence and N, the largest absolute error over the factors of S1 and
//! of ST, as the mean (and the worst) over 20 seeds. `cargo run --release --example
//! sobol_convergence`.

use std::f64::consts::PI;

use talus::studies::analysis::reference::{evaluate, g_function, g_function_indices, ishigami, ishigami_indices};
use talus::studies::analysis::{analyse, Analysis};
use talus::studies::design::{Design, Distribution, Method, Sequence};

const SEEDS: u64 = 20;

/// A test function: name, scales of its inputs (around 0), the function, exact S1 and ST.
type Case<'a> = (&'a str, Vec<f64>, &'a dyn Fn(&[f64]) -> f64, Vec<f64>, Vec<f64>);

/// The largest |S1 − exact| and |ST − exact| of one design.
fn errors(design: &Design, f: &dyn Fn(&[f64]) -> f64, s1: &[f64], st: &[f64]) -> (f64, f64) {
    let rows = evaluate(design, f);
    let factors: Vec<String> = (0..design.factors()).map(|i| format!("x{}", i + 1)).collect();
    let Some(Analysis::Sobol { indices, .. }) = analyse(design, &rows, &factors, &["y".into()], 1) else {
        unreachable!("a Sobol design gives a Sobol analysis")
    };
    let worst = |got: &dyn Fn(usize) -> f64, exact: &[f64]| {
        (0..exact.len()).map(|j| (got(j) - exact[j]).abs()).fold(0.0, f64::max)
    };
    (worst(&|j| indices[j].first_order, s1), worst(&|j| indices[j].total_order, st))
}

fn main() {
    let (i1, it, _) = ishigami_indices(7.0, 0.1);
    let coefficients = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0];
    let (g1, gt) = g_function_indices(&coefficients);
    let ishigami_f = |x: &[f64]| ishigami(x, 7.0, 0.1);
    let g_f = |x: &[f64]| g_function(&x.iter().map(|x| x + 0.5).collect::<Vec<_>>(), &coefficients);
    let cases: [Case; 2] =
        [("Ishigami", vec![PI; 3], &ishigami_f, i1.to_vec(), it.to_vec()), ("g-function", vec![0.5; 6], &g_f, g1, gt)];
    println!("| function | N | S1 error, quasi | S1 error, pseudo | ST error, quasi | ST error, pseudo |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, scales, f, s1, st) in &cases {
        for n in [256usize, 512, 1024, 2048, 4096, 8192] {
            let mut cells = Vec::new();
            for sequence in [Sequence::Sobol, Sequence::PseudoRandom] {
                let runs: Vec<(f64, f64)> = (0..SEEDS)
                    .map(|seed| {
                        let design = Design {
                            method: Method::Sobol,
                            scales: scales.clone(),
                            groups: (0..scales.len()).map(|p| vec![p]).collect(),
                            seed,
                            samples: n,
                            distribution: Distribution::Uniform,
                            levels: 4,
                            sequence,
                            second_order: false,
                            given: None,
                        };
                        errors(&design, *f, s1, st)
                    })
                    .collect();
                cells.push(runs.iter().map(|r| r.0).collect::<Vec<_>>());
                cells.push(runs.iter().map(|r| r.1).collect::<Vec<_>>());
            }
            let show = |v: &Vec<f64>| {
                format!("{:.4} ({:.4})", v.iter().sum::<f64>() / v.len() as f64, v.iter().cloned().fold(0.0, f64::max))
            };
            println!(
                "| {name} | {n} | {} | {} | {} | {} |",
                show(&cells[0]),
                show(&cells[2]),
                show(&cells[1]),
                show(&cells[3])
            );
        }
    }
    println!("mean (worst) over {SEEDS} seeds of the largest absolute error over the factors");
}

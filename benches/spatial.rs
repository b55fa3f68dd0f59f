//! The spatial statics against the planar statics of the same load range, in one process:
//! `cargo bench --bench spatial` prints each sweep's median time and the ratios (the issue's
//! bound: a 51-step 6-DOF sweep within 4x the planar sweep). Quick mode (`-- --quick`) runs
//! each a few times, for CI, and asserts nothing about time.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use talus::calibration::calibrate;
use talus::experiment::Experiment;
use talus::spatial::equilibrium::{SpatialSolver, FREE};
use talus::spatial::model::SpatialModel;
use talus::spatial::pose::Chart;
use talus::spatial::sweep::{spatial_sweep, Axis, SpatialLoading};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{decimal_steps, sweep, SweepSpec};

/// Median time of `f` over repeats filling about `budget`, after a warm-up.
fn median(budget: Duration, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    let once = t.elapsed().as_secs_f64().max(1e-9);
    let n = ((budget.as_secs_f64() / once) as usize).clamp(5, 20_000);
    let mut times: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[n / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let budget = Duration::from_millis(if quick { 1 } else { 1500 });
    let experiment = Experiment::from_file(Path::new("experiments/paper.toml")).expect("experiment");
    let settings = experiment.calibration_settings();
    let c = calibrate(&experiment.atlas, &settings).expect("calibration");
    let planar = PlanarModel::new(&experiment.atlas, settings.law, &c.params()).expect("a valid model");
    let spatial = SpatialModel::new(&experiment.atlas, settings.law, &[]).expect("a valid model");
    let (solver, spatial_solver) = (EquilibriumSolver::new(), SpatialSolver::new());
    let spec = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 };
    let planar_time = median(budget, || {
        black_box(sweep(&planar, &spec, &solver).expect("a valid sweep"));
    });
    println!("{:<52} {:>9.1} µs", "planar sweep, -5 .. 5 N*m, 51 steps", planar_time * 1e6);
    for axis in [Axis::Plantarflexion, Axis::Inversion, Axis::InternalRotation] {
        let loading = SpatialLoading {
            axis,
            moments_nm: decimal_steps(-5.0, 5.0, 51),
            force_n: Vector3::zeros(),
            held: FREE,
            held_at: Chart::zeros(),
            left: false,
        };
        let t = median(budget, || {
            black_box(spatial_sweep(&spatial, &loading, &spatial_solver));
        });
        let s = spatial_sweep(&spatial, &loading, &spatial_solver);
        let evaluations: u32 = s.points.iter().map(|p| p.evaluations).sum();
        println!(
            "{:<52} {:>9.1} µs  {:>5.2}x planar  ({:.1} evaluations per step)",
            format!("6-DOF sweep about {}, 51 steps", axis.name()),
            t * 1e6,
            t / planar_time,
            evaluations as f64 / 51.0
        );
    }
}

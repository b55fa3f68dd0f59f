//! The spatial statics against the planar statics of the same load range, in one process:
//! `cargo bench --bench spatial` prints each sweep's median time and the ratios (the issue's
//! bound: a 51-step 6-DOF sweep within 4x the planar sweep). Quick mode (`-- --quick`) runs
//! each a few times, for CI, and asserts nothing about time.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use talus::calibration::calibrate;
use talus::equilibrium::decimal_steps;
use talus::experiment::load::{Axis, Direction};
use talus::experiment::Experiment;
use talus::spatial::equilibrium::{SpatialSolver, FREE};
use talus::spatial::model::SpatialModel;
use talus::spatial::pose::Chart;
use talus::spatial::sweep::{spatial_sweep, SpatialLoading};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep, SweepSpec};

/// Medians of `base` and `f` timed in alternation (one of each per round, over about
/// `budget`), and the median of their per-round ratios: a shared machine's slow and fast
/// spells fall on both alike.
fn paired(budget: Duration, mut base: impl FnMut(), mut f: impl FnMut()) -> (f64, f64, f64) {
    let time = |g: &mut dyn FnMut()| {
        let t = Instant::now();
        g();
        t.elapsed().as_secs_f64()
    };
    let once = time(&mut base) + time(&mut f);
    let n = ((budget.as_secs_f64() / once.max(1e-9)) as usize).clamp(5, 20_000);
    let mut rounds: Vec<(f64, f64)> = (0..n).map(|_| (time(&mut base), time(&mut f))).collect();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut ratios: Vec<f64> = rounds.iter().map(|(b, x)| x / b).collect();
    let (mut bs, mut xs): (Vec<f64>, Vec<f64>) = rounds.drain(..).unzip();
    (median(&mut bs), median(&mut xs), median(&mut ratios))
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
    let planar_sweep = || {
        black_box(sweep(&planar, &spec, &solver).expect("a valid sweep"));
    };
    for axis in [Axis::Plantarflexion, Axis::Inversion, Axis::InternalRotation] {
        let loading = SpatialLoading::moments(
            Direction::named(axis, false).unit,
            decimal_steps(-5.0, 5.0, 51),
            FREE,
            Chart::zeros(),
        );
        let (base, t, ratio) = paired(budget, planar_sweep, || {
            black_box(spatial_sweep(&spatial, &loading, &spatial_solver));
        });
        let s = spatial_sweep(&spatial, &loading, &spatial_solver);
        let evaluations: u32 = s.points.iter().map(|p| p.evaluations).sum();
        println!(
            "{:<44} {:>8.1} µs against the planar sweep's {:>6.1} µs: {:.2}x ({:.1} evaluations per step)",
            format!("6-DOF sweep about {}, 51 steps", axis.name()),
            t * 1e6,
            base * 1e6,
            ratio,
            evaluations as f64 / 51.0
        );
    }
}

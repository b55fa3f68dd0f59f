//! One job repeated K times, for counting instructions under callgrind (bench/instructions.sh
//! takes the difference between two K, so that start-up cancels): `sample K` evaluates K
//! Monte Carlo samples of experiments/monte_carlo.toml on one thread (the study's sample path,
//! without its CSV); `paper K` runs the paper experiment K times on the literature atlas with
//! its census off (the pipeline of bench/scipy_baseline.py); `sweep K` runs sim #2's 51-step
//! sweep K times on the literature atlas's calibrated model; `table K` builds that sweep's table
//! (its CSV's columns, what `talus.sweep` returns beside it) K times; `calibration K` calibrates the
//! literature atlas K times; `spatial K` runs the 6-DOF inversion sweep of experiments/spatial.toml
//! (−5 .. 5 N·m, 51 steps, every coordinate free) K times. Any of them is a loop for a profiler (`cargo build --profile
//! profiling` keeps line tables).

use std::hint::black_box;
use std::path::Path;

use talus::calibration::calibrate;
use talus::equilibrium::decimal_steps;
use talus::experiment::load::{Axis, Direction};
use talus::experiment::{run_experiment, Experiment};
use talus::formats::tables::sweep_table;
use talus::geometry::atlas::Atlas;
use talus::model::law::Law;
use talus::spatial::equilibrium::{SpatialSolver, FREE};
use talus::spatial::model::SpatialModel;
use talus::spatial::pose::Chart;
use talus::spatial::sweep::{spatial_sweep, SpatialLoading};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep, SweepSpec};
use talus::studies::{Overrides, Samples, Study};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let (job, k) = match args.as_slice() {
        [job, k] => (job.as_str(), k.parse::<usize>().expect("K is a count")),
        _ => panic!("usage: instructions sample|paper|sweep|table|calibration|spatial K"),
    };
    let solver = EquilibriumSolver::new();
    match job {
        "sample" => {
            let study = Study::from_file(
                Path::new("experiments/monte_carlo.toml"),
                &Overrides { samples: Samples::Count(k.max(1)), seed: None },
            )
            .expect("the bundled study");
            for i in 0..k {
                black_box(study.evaluate(&study.design.point(i), &solver).expect("a sample"));
            }
        }
        "paper" => {
            let mut experiment = literature_paper();
            for sim in &mut experiment.file.simulations {
                sim.census_deg = None;
            }
            for _ in 0..k {
                black_box(run_experiment(&experiment, &solver).expect("the paper experiment"));
            }
        }
        "sweep" => {
            let (model, spec) = literature_sim2();
            for _ in 0..k {
                black_box(sweep(&model, &spec, &solver).expect("a valid sweep"));
            }
        }
        "table" => {
            let (model, spec) = literature_sim2();
            let swept = sweep(&model, &spec, &solver).expect("a valid sweep");
            for _ in 0..k {
                black_box(sweep_table(&model, &swept));
            }
        }
        "spatial" => {
            let experiment =
                Experiment::from_file(Path::new("experiments/spatial.toml")).expect("the spatial experiment");
            let model = SpatialModel::new(&experiment.atlas, Law::Funk, &[]).expect("a valid model");
            let axis = Direction::named(Axis::Inversion, false).unit;
            let loading = SpatialLoading::moments(axis, decimal_steps(-5.0, 5.0, 51), FREE, Chart::zeros());
            let solver = SpatialSolver::new();
            for _ in 0..k {
                black_box(spatial_sweep(&model, &loading, &solver));
            }
        }
        "calibration" => {
            let experiment = literature_paper();
            let settings = experiment.calibration_settings();
            for _ in 0..k {
                black_box(calibrate(&experiment.atlas, &settings).expect("calibration"));
            }
        }
        other => panic!("no job {other:?}: sample, paper, sweep, table, calibration or spatial"),
    }
}

/// The paper experiment on the literature atlas.
fn literature_paper() -> Experiment {
    let mut experiment = Experiment::from_file(Path::new("experiments/paper.toml")).expect("the paper experiment");
    experiment.atlas = Atlas::from_file(Path::new("atlas_geometry/borucka2019.toml")).expect("the literature atlas");
    experiment
}

/// The literature atlas's calibrated planar model and sim #2's loads (−5 .. 5 N·m, 51 steps).
fn literature_sim2() -> (PlanarModel, SweepSpec) {
    let experiment = literature_paper();
    let settings = experiment.calibration_settings();
    let c = calibrate(&experiment.atlas, &settings).expect("calibration");
    let model = PlanarModel::new(&experiment.atlas, settings.law, &c.params()).expect("a valid model");
    (model, SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 })
}

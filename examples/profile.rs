//! A loop over one pipeline stage for profilers such as `valgrind --tool=callgrind`:
//! `cargo run --release --example profile -- calibration|sweep|experiment [N]`.
use std::path::Path;

use talus::calibration::{calibrate, CalibrationSettings};
use talus::experiment::{run_experiment, Experiment};
use talus::geometry::atlas::Atlas;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep, SweepSpec};

fn main() {
    let stage = std::env::args().nth(1).unwrap_or_else(|| "calibration".into());
    let n: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(200);
    let atlas = Atlas::from_file(Path::new("atlas_geometry/borucka2019.toml")).expect("atlas");
    let settings = CalibrationSettings::default();
    let solver = EquilibriumSolver::new();
    let model = PlanarModel::new(&atlas, settings.law, &calibrate(&atlas, &settings).expect("calibration").params())
        .expect("a valid model");
    let experiment = Experiment::from_file(Path::new("experiments/paper.toml")).expect("experiment");
    let spec = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 };
    for _ in 0..n {
        match stage.as_str() {
            "sweep" => drop(std::hint::black_box(sweep(&model, &spec, &solver).expect("a valid sweep"))),
            "experiment" => drop(std::hint::black_box(run_experiment(&experiment, &solver).expect("experiment"))),
            _ => drop(std::hint::black_box(calibrate(&atlas, &settings).expect("calibration"))),
        }
    }
}

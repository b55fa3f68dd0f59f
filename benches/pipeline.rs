//! Benchmarks of every pipeline stage, as medians over repeated runs in one process, and Monte
//! Carlo throughput at 1 and 2 threads: `cargo bench --bench pipeline [-- --json FILE] [--quick]`
//! (`--quick`: a few repeats of each stage and small studies, for CI: it must build and run).
//! Absolute times on shared machines are noise; compare ratios measured in the same run
//! (bench/compare.sh runs the SciPy baseline beside it).
//!
//! A bench binary, not criterion: the ratios it reports are against baselines run in the same
//! process (and the SciPy one beside it), which criterion's saved baselines of earlier runs are
//! not; criterion 0.8 would bring 27 crates new to talus, cc among them (cargo tree, 2026-12-23).

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use talus::calibration::calibrate;
use talus::calibration::ligament::{fit_group, GroupMember, Member, Projected};
use talus::experiment::{run_experiment, Experiment};
use talus::formats::tables::sweep_table;
use talus::geometry::atlas::Atlas;
use talus::solver::driver::SolverSettings;
use talus::solver::statistics::Sigma;
use talus::statics::bracket::bracket;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep, Census, SweepSpec};
use talus::studies::{run_study, Overrides, RunOptions, Samples, Study};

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

fn work(n: u64) -> f64 {
    (0..n).map(|i| ((i as f64) * 1e-9).sin()).sum()
}

fn main() {
    let json = std::env::args().skip_while(|a| a != "--json").nth(1);
    let quick = std::env::args().any(|a| a == "--quick");
    let budget = Duration::from_millis(if quick { 1 } else { 800 });
    // Every stage on the atlas of the paper experiment, as the SciPy baseline does.
    // The pipeline as the SciPy baseline runs it: the census of equilibria (census_deg) is a
    // report of talus's own, timed on its own row.
    let mut experiment = Experiment::from_file(Path::new("experiments/paper.toml")).expect("experiment");
    let census_deg = experiment.file.simulations[0].census_deg.unwrap_or(90.0);
    for sim in &mut experiment.file.simulations {
        sim.census_deg = None;
    }
    let atlas = experiment.atlas.clone();
    let settings = experiment.calibration_settings();
    let c = calibrate(&atlas, &settings).expect("calibration");
    let model = PlanarModel::new(&atlas, settings.law, &c.params()).expect("a valid model");
    let solver = EquilibriumSolver::new();

    let att = GroupMember {
        name: "ATT".into(),
        member: Member::new(
            c.targets.ligaments[0].points.iter().map(|p| p.strain_2d).collect(),
            c.targets.ligaments[0].points.iter().map(|p| p.force_3d_sag).collect(),
        ),
        literature: [atlas.ligaments[0].a, atlas.ligaments[0].b],
        fixed: [None; 2],
        start_b: None,
    };
    let open = [[0.0, f64::INFINITY]; 2];
    let spec = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 };
    let near = sweep(&model, &SweepSpec { from_nm: 1.8, to_nm: 2.0, steps: 2 }, &solver).expect("a valid sweep");
    let q_prev = near.points[0].q;

    let mut rows: Vec<(&str, f64)> = Vec::new();
    rows.push((
        "one ligament fit (ATT)",
        median(budget, || {
            black_box(
                fit_group(
                    settings.law,
                    std::slice::from_ref(&att),
                    [false; 2],
                    &open,
                    &SolverSettings::default(),
                    Sigma::Relative,
                )
                .unwrap(),
            );
        }),
    ));
    // The projected problem of ATT (Eq. 10 in B alone) solved by the same LM twice: on the
    // stack (what the calibration runs), and as an argmin problem through the Executor.
    let projected = Projected::new(settings.law, &att.member, None, 0.0);
    let lm = SolverSettings::default().lm().expect("default settings");
    let b0 = att.literature[1];
    rows.push((
        "projected ATT fit, scalar LM on the stack",
        median(budget, || {
            black_box(lm.minimize_scalar(&mut projected.clone(), b0, 100).unwrap());
        }),
    ));
    rows.push((
        "projected ATT fit, the same LM through argmin's Executor",
        median(budget, || {
            black_box(
                talus::solver::lm::minimize(projected.clone(), nalgebra::DVector::from_element(1, b0), lm.clone(), 100)
                    .unwrap(),
            );
        }),
    ));
    rows.push((
        "six-ligament calibration (with 3D targets)",
        median(budget, || {
            black_box(calibrate(&atlas, &settings).unwrap());
        }),
    ));
    rows.push((
        "one equilibrium solve (2.0 N*m from the 1.8 N*m pose)",
        median(budget, || {
            black_box(solver.solve(&model, &talus::statics::model::PlanarLoad::moment(2.0), q_prev).unwrap());
        }),
    ));
    rows.push((
        "one 51-step sweep (-5 .. 5 N*m)",
        median(budget, || {
            black_box(sweep(&model, &spec, &solver).expect("a valid sweep"));
        }),
    ));
    // What the CSV and Python's DataFrame add to a sweep: each load's element states and stability.
    let swept = sweep(&model, &spec, &solver).expect("a valid sweep");
    rows.push((
        "that sweep's table (the rows of its CSV and DataFrame)",
        median(budget, || {
            black_box(sweep_table(&model, &swept));
        }),
    ));
    rows.push((
        "whole paper experiment (calibrations + simulations #1-#3)",
        median(budget, || {
            black_box(run_experiment(&experiment, &solver).unwrap());
        }),
    ));
    // The literature atlas's sweep, and the reduced-moment scan alone on the first load out of
    // neutral (what a load Newton cannot start costs).
    let literature = Atlas::from_file(Path::new("atlas_geometry/borucka2019.toml")).expect("atlas");
    let literature_model =
        PlanarModel::new(&literature, settings.law, &calibrate(&literature, &settings).expect("calibration").params())
            .expect("a valid model");
    rows.push((
        "one 51-step sweep on the literature atlas",
        median(budget, || {
            black_box(sweep(&literature_model, &spec, &solver).expect("a valid sweep"));
        }),
    ));
    rows.push((
        "reduced-moment scan and bracket, 0.2 N*m from neutral",
        median(budget, || {
            black_box(
                bracket(
                    &model,
                    &talus::statics::model::PlanarLoad::moment(0.2),
                    nalgebra::Vector3::zeros(),
                    solver.tolerance(),
                )
                .unwrap(),
            );
        }),
    ));
    rows.push((
        "census of equilibria of one model (+-90 deg, 0.25 deg steps)",
        median(budget, || {
            black_box(
                Census::of(&model, &talus::statics::model::PlanarLoad::default(), census_deg).expect("a valid census"),
            );
        }),
    ));
    // The identification's Jacobian of its 16 targets by the 36 coordinates: exact (one run and
    // the sensitivities) against forward differences (37 runs), one thread each.
    let id = talus::identify::Identification::from_file(Path::new("experiments/identify_paper.toml")).expect("id");
    let outputs: Vec<talus::experiment::output::Output> =
        id.file.targets.iter().map(|t| t.output.parse().expect("an output")).collect();
    // Its starting point: the paper experiment on the literature atlas.
    let mut base = experiment.clone();
    base.atlas = Atlas::from_file(Path::new("atlas_geometry/borucka2019.toml")).expect("atlas");
    let parameters = talus::geometry::pattern::expand(
        &id.file.parameters.iter().map(|p| p.pattern.clone()).collect::<Vec<_>>(),
        &base.atlas,
        Path::new("experiments/identify_paper.toml"),
    )
    .expect("patterns")
    .into_iter()
    .map(|(p, _)| p)
    .collect::<Vec<_>>();
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a pool");
    let exact = median(budget, || {
        one_thread.install(|| {
            let (e, r) =
                talus::experiment::perturbed::perturbed_run(&base, &parameters, &[0.0; 36], &solver, true, &[])
                    .expect("a run");
            black_box(talus::experiment::sensitivity::output_jacobian(&e, &r, &parameters, &outputs).unwrap());
        })
    });
    let forward = median(budget, || {
        for k in 0..=parameters.len() {
            let mut d = vec![0.0; parameters.len()];
            if k > 0 {
                d[k - 1] = 1e-4;
            }
            black_box(
                talus::experiment::perturbed::perturbed_outputs(&base, &parameters, &d, &outputs, &solver).unwrap(),
            );
        }
    });
    rows.push(("identify_paper Jacobian, 16 x 36, exact (one thread)", exact));
    rows.push(("identify_paper Jacobian, 16 x 36, forward differences", forward));
    let s = sweep(&model, &spec, &solver).expect("a valid sweep");
    let iterations: u32 = s.points.iter().map(|p| p.iterations).sum();
    let evaluations: u32 = s.points.iter().map(|p| p.evaluations).sum();
    let first_out: Vec<u32> = s.points.iter().filter(|p| p.m_ext_nm.abs() == 0.2).map(|p| p.iterations).collect();

    println!("{:<58} {:>14}", "stage", "median");
    for (name, t) in &rows {
        println!("{name:<58} {:>11.1} µs", t * 1e6);
    }
    println!(
        "sweep -5 .. 5 N*m: {:.2} Newton iterations and {:.2} evaluations per load step ({} loads)",
        iterations as f64 / s.points.len() as f64,
        evaluations as f64 / s.points.len() as f64,
        s.points.len()
    );
    println!("first loads out of neutral (-0.2 and +0.2 N*m): {first_out:?} Newton iterations");
    println!("identification Jacobian: forward differences take {:.1}x the exact one", forward / exact);

    // Monte Carlo throughput: the bundled study's design, 4000 samples, at 1 and 2 threads
    // (the best of three runs each: the other core of a shared machine comes and goes).
    let study = Study::from_file(
        Path::new("experiments/monte_carlo.toml"),
        &Overrides { samples: Samples::Count(if quick { 40 } else { 4000 }), seed: None },
    )
    .expect("study");
    let mut rate = [0.0; 2];
    for (k, threads) in [1usize, 2].into_iter().enumerate() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        for _ in 0..3 {
            let t = Instant::now();
            pool.install(|| {
                use rayon::prelude::*;
                (0..study.design.len()).into_par_iter().for_each(|i| {
                    black_box(study.evaluate(&study.design.point(i), &solver).ok());
                })
            });
            rate[k] = f64::max(rate[k], study.design.len() as f64 / t.elapsed().as_secs_f64());
        }
    }
    // Whole studies (streamed samples.csv, analysis with 1000 bootstrap resamples, figures) at
    // 2 threads, from 1 000 to 100 000 samples: time per sample.
    let dir = std::env::temp_dir().join(format!("talus-bench-{}", std::process::id()));
    let mut per_sample = Vec::new();
    let sizes: &[usize] = if quick { &[100] } else { &[1_000, 10_000, 100_000] };
    for &n in sizes {
        let study = Study::from_file(
            Path::new("experiments/monte_carlo.toml"),
            &Overrides { samples: Samples::Count(n), seed: None },
        )
        .expect("study");
        let t = Instant::now();
        run_study(
            &study,
            &RunOptions { out: dir.clone(), threads: Some(2), resume: false, progress: None, cancel: None },
        )
        .expect("study");
        per_sample.push((n, t.elapsed().as_secs_f64() / n as f64));
        let _ = std::fs::remove_dir_all(&dir);
    }
    // What this machine gives two threads of pure arithmetic, for reference.
    let t = Instant::now();
    black_box(work(100_000_000));
    let single = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let h = std::thread::spawn(|| black_box(work(50_000_000)));
    black_box(work(50_000_000));
    h.join().expect("thread");
    let dual = t.elapsed().as_secs_f64();
    println!(
        "Monte Carlo samples/s: {:.0} at 1 thread, {:.0} at 2 threads, speed-up {:.2}x",
        rate[0],
        rate[1],
        rate[1] / rate[0]
    );
    println!("  (this machine, two threads of pure arithmetic: speed-up {:.2}x)", single / dual);
    for (n, t) in &per_sample {
        println!("  whole study of {n:>6} samples at 2 threads: {:.1} µs per sample", t * 1e6);
    }
    if let Some(path) = json {
        let mut out = serde_json::Map::new();
        for (name, t) in &rows {
            out.insert(name.to_string(), (*t).into());
        }
        out.insert("iterations_per_load".into(), (iterations as f64 / s.points.len() as f64).into());
        out.insert("evaluations_per_load".into(), (evaluations as f64 / s.points.len() as f64).into());
        out.insert("first_load_iterations".into(), first_out.iter().map(|&i| serde_json::Value::from(i)).collect());
        out.insert("mc_rate_1".into(), rate[0].into());
        out.insert("mc_rate_2".into(), rate[1].into());
        out.insert("arith_speedup_2".into(), (single / dual).into());
        let studies: serde_json::Map<_, _> = per_sample.iter().map(|(n, t)| (n.to_string(), (*t).into())).collect();
        out.insert("study_seconds_per_sample".into(), studies.into());
        std::fs::write(&path, serde_json::to_string_pretty(&out).expect("json")).expect("write json");
    }
}

//! The spatial campaign: perturbed atlases (every attachment coordinate shifted by a seeded
//! Gaussian, σ = 1 and 2 mm, 1 000 atlases each in CI and 10 000 behind `--ignored`, around the
//! default atlas) through the three ±5 N·m sweeps in six degrees of freedom, and the inversion
//! sweep again with ATF and CF cut (free play until ATT engages). Every accepted step's net load is computed
//! again from its pose and applied load; a step not accepted counts as missed when a
//! multi-start from a grid of 75 poses (Newton, then the damped motion, from each) finds an
//! equilibrium under its load that the wrench confirms: existence judged apart from the
//! sweep's path. The high-load campaign takes the same atlases to ±40 N·m about every axis
//! and to 300 N of drawer, intact and sectioned: there a step may be reported at double
//! precision's floor (`precision`), which the test confirms itself from the step's element
//! forces (its net load within 64 ε of their summed magnitudes), or it counts as missed.

use crate::support::campaign::perturbed;

use std::path::PathBuf;

use talus::equilibrium::{decimal_steps, FailureReason};
use talus::experiment::load::{Axis, Direction};
use talus::geometry::atlas::Atlas;
use talus::spatial::equilibrium::{SpatialSolver, FREE};
use talus::spatial::model::{Load, SpatialModel};
use talus::spatial::pose::{Chart, SpatialPose};
use talus::spatial::sweep::{spatial_sweep, SpatialLoading};

#[derive(Debug, Default)]
struct Tally {
    atlases: usize,
    invalid: usize,
    steps: usize,
    accepted: usize,
    /// Steps reported at the rounding floor, confirmed by the test.
    at_floor: usize,
    missed: usize,
    without_equilibrium: usize,
    bad_residual: usize,
    worst_residual: f64,
}

/// Whether a step not accepted is balanced to double precision, judged from its own numbers: its
/// net load, recomputed at its best pose, within 64 ε of the summed magnitudes of what acts on
/// the TCS there (each element's force with a 60 mm lever, the applied load's).
fn balanced_to_double_precision(model: &SpatialModel, p: &talus::spatial::sweep::SpatialPoint) -> bool {
    const LEVER_MM: f64 = 60.0;
    let pose = SpatialPose::from_chart(&p.x);
    let state = model.state(&pose);
    let forces: f64 = state.cables.iter().map(|c| c.force.abs()).sum::<f64>()
        + state.contacts.iter().map(|c| c.force.abs()).sum::<f64>();
    let scale = (forces + p.load.force.norm()) * (1.0 + LEVER_MM) + p.load.moment.norm();
    model.wrench(&pose, &p.load).abs().sum() <= 64.0 * f64::EPSILON * scale
}

/// Whether some pose balances `load`, by Newton and then the damped motion from each pose of a
/// grid (α in 5 values over ±0.6 rad, β and γ in 3 values over ±0.3 rad, t at zero), each
/// outcome confirmed by the wrench.
fn exists(model: &SpatialModel, load: &Load, solver: &SpatialSolver) -> bool {
    let tol = solver.tolerance();
    for a in [-0.6, -0.3, 0.0, 0.3, 0.6] {
        for b in [-0.3, 0.0, 0.3] {
            for g in [-0.3, 0.0, 0.3] {
                let x0 = Chart::new(a, b, g, 0.0, 0.0, 0.0);
                let found = solver.newton(model, load, &FREE, x0).or_else(|_| solver.relax(model, load, &FREE, x0));
                if let Ok(eq) = found {
                    if model.wrench(&SpatialPose::from_chart(&eq.x), &eq.load).abs().sum() < tol {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Which sweeps a campaign runs on each atlas: the ±5 N·m ones, or the high loads.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Loads {
    Moderate,
    High,
}

/// The sweeps of `loads` on one atlas: (its model with the cut, the axis, the loading).
fn sweeps(atlas: &Atlas, loads: Loads) -> Option<Vec<(SpatialModel, Axis, SpatialLoading)>> {
    let model = |cut: &[&str]| {
        let cut: Vec<String> = cut.iter().map(|c| c.to_string()).collect();
        SpatialModel::new(atlas, talus::model::law::Law::Funk, &cut).ok()
    };
    let moments = |axis: Axis, to: f64, steps: usize| {
        SpatialLoading::moments(Direction::named(axis, false).unit, decimal_steps(-to, to, steps), FREE, Chart::zeros())
    };
    let mut out = Vec::new();
    match loads {
        Loads::Moderate => {
            for axis in [Axis::Plantarflexion, Axis::Inversion, Axis::InternalRotation] {
                out.push((model(&[])?, axis, moments(axis, 5.0, 41)));
            }
            out.push((model(&["ATF", "CF"])?, Axis::Inversion, moments(Axis::Inversion, 5.0, 41)));
        }
        Loads::High => {
            // The drawer acts at the contacts' centroid, as the experiments' default point.
            let n = atlas.contacts.len() as f64;
            let centroid = atlas
                .contacts
                .iter()
                .fold(nalgebra::Vector3::zeros(), |s, c| s + nalgebra::Vector3::from(c.tcs_center) / n);
            for cut in [&[][..], &["ATF"][..], &["ATF", "CF"][..]] {
                for axis in [Axis::Plantarflexion, Axis::Inversion, Axis::InternalRotation, Axis::Supination] {
                    out.push((model(cut)?, axis, moments(axis, 40.0, 41)));
                }
                for axis in [Axis::AnteriorDrawer, Axis::PosteriorDrawer] {
                    let loading = SpatialLoading {
                        base: Load { point: centroid, ..Load::default() },
                        rate: Load { force: Direction::named(axis, false).unit, ..Load::default() },
                        values: decimal_steps(0.0, 300.0, 31),
                        held: FREE,
                        held_at: Chart::zeros(),
                    };
                    out.push((model(cut)?, axis, loading));
                }
            }
        }
    }
    Some(out)
}

fn campaign(sigma: f64, count: u64, seed: u64, loads: Loads) -> Tally {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let base = Atlas::from_file(root.join("atlas_geometry/borucka2019-map.toml")).unwrap();
    let solver = SpatialSolver::new();
    let mut t = Tally::default();
    for i in 0..count {
        let atlas = perturbed(&base, sigma, seed, i);
        let Some(cases) = sweeps(&atlas, loads) else {
            t.invalid += 1;
            continue;
        };
        t.atlases += 1;
        for (model, axis, loading) in &cases {
            for p in spatial_sweep(model, loading, &solver).points {
                t.steps += 1;
                match p.pose() {
                    Some(pose) => {
                        t.accepted += 1;
                        let r = model.wrench(&pose, &p.load).abs().sum();
                        t.worst_residual = t.worst_residual.max(r);
                        t.bad_residual += usize::from(r >= solver.tolerance());
                    }
                    None if p.reason == Some(FailureReason::Precision) && balanced_to_double_precision(model, &p) => {
                        t.at_floor += 1
                    }
                    None if p.reason == Some(FailureReason::Precision) || exists(model, &p.load, &solver) => {
                        t.missed += 1;
                        let which = if model.cables.len() < 6 { "sectioned " } else { "" };
                        eprintln!("#{i} {which}{} at {}: missed ({:?})", axis.name(), p.prescribed, p.reason);
                    }
                    None => t.without_equilibrium += 1,
                }
            }
        }
    }
    eprintln!("sigma {sigma} {loads:?}: {t:?}");
    t
}

#[test]
fn every_spatial_step_with_an_equilibrium_is_accepted_on_2000_atlases() {
    for (sigma, seed) in [(1.0, 11), (2.0, 13)] {
        let t = campaign(sigma, 1000, seed, Loads::Moderate);
        assert_eq!((t.missed, t.bad_residual, t.at_floor), (0, 0, 0), "{t:?}");
        // The loader refuses an atlas whose attachment is carried more than 2 mm across the
        // sagittal plane, to the other side of the joint (PTF's talar attachment lies 3 mm
        // lateral): 7 of 1000 at 2 mm (59 before the 2 mm margin).
        assert!(t.atlases >= 900 && t.steps >= 900 * 164, "{t:?}");
    }
}

#[test]
#[ignore = "the long campaign, 10 000 atlases at 2 mm: cargo test --release -- --ignored spatial_campaign"]
fn every_spatial_step_with_an_equilibrium_is_accepted_on_10000_atlases() {
    let t = campaign(2.0, 10_000, 17, Loads::Moderate);
    assert_eq!((t.missed, t.bad_residual), (0, 0), "{t:?}");
}

/// To ±40 N·m about every axis and 300 N of drawer, intact, with ATF cut and with ATF and CF
/// cut, on 100 atlases at σ = 1 mm: every step accepted, confirmed at double precision's floor,
/// or without an equilibrium by the grid.
#[test]
fn every_spatial_step_at_high_loads_is_accepted_or_at_the_rounding_floor_on_100_atlases() {
    let t = campaign(1.0, 100, 19, Loads::High);
    assert_eq!((t.missed, t.bad_residual), (0, 0), "{t:?}");
    assert!(t.atlases >= 95 && t.steps >= 95 * 18 * 41 - 95 * 6 * 10 && t.at_floor > 0, "{t:?}");
}

#[test]
#[ignore = "the long high-load campaign, 2 000 atlases at 2 mm: cargo test --release -- --ignored spatial_campaign"]
fn every_spatial_step_at_high_loads_is_accepted_or_at_the_rounding_floor_on_2000_atlases() {
    let t = campaign(2.0, 2_000, 23, Loads::High);
    assert_eq!((t.missed, t.bad_residual), (0, 0), "{t:?}");
}

/// The judge itself: an equilibrium under 5 N·m of plantarflexion exists for the intact default
/// atlas, and none for its contacts alone: every contact force passes through its sphere's
/// centre, and both centres lie on one line parallel to z, so no contact force has a moment
/// about it to oppose a moment about z.
#[test]
fn the_grid_judge_finds_an_equilibrium_where_one_exists_and_none_where_none_does() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let atlas = Atlas::from_file(root.join("atlas_geometry/borucka2019-map.toml")).unwrap();
    let all: Vec<String> = atlas.ligaments.iter().map(|l| l.name.clone()).collect();
    let load = Load { moment: nalgebra::Vector3::new(0.0, 0.0, -5000.0), ..Load::default() };
    let solver = SpatialSolver::new();
    let intact = SpatialModel::new(&atlas, talus::model::law::Law::Funk, &[]).unwrap();
    assert!(exists(&intact, &load, &solver));
    let bare = SpatialModel::new(&atlas, talus::model::law::Law::Funk, &all).unwrap();
    assert!(!exists(&bare, &load, &solver));
    // And the sweep on it accepts the unloaded step only, naming why for the others.
    let loading = SpatialLoading::moments(
        Direction::named(Axis::Plantarflexion, false).unit,
        vec![0.0, 5.0],
        FREE,
        Chart::zeros(),
    );
    let s = spatial_sweep(&bare, &loading, &solver);
    assert!(s.points[0].accepted && !s.points[1].accepted && s.points[1].reason.is_some(), "{:?}", s.points[1]);
}

/// Found by the 10 000-atlas campaign (seed 17, σ = 2 mm, #7564, ATF and CF cut): out of
/// neutral under −0.25 N·m of inversion the damped motion grew Δt without bound and its steps,
/// Newton's by then, cycled between two poses 0.21 from balance until the budget ran out. The
/// equilibrium lies 26° of dorsiflexion away; Δt now falls back where the residual rises.
#[test]
fn the_damped_motion_leaves_a_newton_cycle() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let base = Atlas::from_file(root.join("atlas_geometry/borucka2019-map.toml")).unwrap();
    let atlas = perturbed(&base, 2.0, 17, 7564);
    let m = SpatialModel::new(&atlas, talus::model::law::Law::Funk, &["ATF".into(), "CF".into()]).unwrap();
    let load = Load { moment: nalgebra::Vector3::new(-250.0, 0.0, 0.0), ..Load::default() };
    let eq = SpatialSolver::new().relax(&m, &load, &FREE, Chart::zeros()).unwrap();
    assert!(m.wrench(&SpatialPose::from_chart(&eq.x), &eq.load).abs().sum() < 1e-10);
    assert!((eq.x[0] - -0.457_823_612_767_387).abs() < 1e-9, "{}", eq.x);
}

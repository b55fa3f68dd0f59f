//! The statics campaign in the tests: 1 000 perturbed atlases (σ = 1 and 2 mm around both
//! bundled atlases) through the paper's three simulations. Whether an equilibrium exists at a
//! load is decided by an independent dense scan of the reduced moment M(θ) over a whole turn
//! (tests/integration/support/reduced_scan.rs), never by the solver under test.

use crate::support::campaign;

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(atlas: &str, sigma: f64, count: u64) -> campaign::Tally {
    let t = campaign::campaign(&root().join("experiments/paper.toml"), &root().join(atlas), sigma, 7, count);
    eprintln!("{atlas} sigma {sigma}: {t:?}");
    t
}

fn assert_clean(t: &campaign::Tally) {
    assert_eq!((t.missed, t.bad_residual, t.off_path, t.unstable), (0, 0, 0, 0), "defects: {:?}", t.defects);
    assert_eq!(t.unbalanced_within_90, 0, "defects: {:?}", t.defects);
    assert!(t.unbalanced_beyond_90 <= 10, "{t:?}");
}

#[test]
fn every_load_with_an_equilibrium_is_accepted_around_the_identified_atlas() {
    for sigma in [1.0, 2.0] {
        let t = run("atlas_geometry/borucka2019-identified.toml", sigma, 250);
        assert_clean(&t);
        assert!(t.atlases == 250 && t.steps > 30_000);
    }
}

#[test]
fn every_load_with_an_equilibrium_is_accepted_around_the_literature_atlas() {
    for sigma in [1.0, 2.0] {
        let t = run("atlas_geometry/borucka2019.toml", sigma, 250);
        assert_clean(&t);
        assert!(t.atlases == 250 && t.steps > 30_000);
    }
}

/// Atlases that failed before the reduced-moment scan existed (seed 7, σ = 1 mm around the
/// identified atlas: indices 25, 38, 52; σ = 2 mm around the literature atlas: 59, 120), each
/// with every plantarflexion load of simulation #1 from 0.008 N·m unaccepted.
#[test]
fn the_atlases_newton_alone_failed_on_are_solved() {
    let cases = [
        ("atlas_geometry/borucka2019-identified.toml", 1.0, [25u64, 38, 52].as_slice()),
        ("atlas_geometry/borucka2019.toml", 2.0, [59u64, 120].as_slice()),
    ];
    let experiment = talus::experiment::Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    for (atlas, sigma, indices) in cases {
        let base = talus::geometry::atlas::Atlas::from_file(Path::new(&root().join(atlas))).unwrap();
        for &i in indices {
            let mut e = experiment.clone();
            e.atlas = campaign::perturbed(&base, sigma, 7, i);
            let r =
                talus::experiment::run_experiment(&e, &talus::statics::equilibrium::EquilibriumSolver::new()).unwrap();
            assert!(r.failures().is_empty(), "{atlas} #{i}: {:?}", r.failures());
            let sim1 = &r.simulations[0].sweep;
            assert!(
                sim1.points.iter().any(|p| p.method == talus::statics::equilibrium::Method::Bracketing),
                "{atlas} #{i}"
            );
        }
    }
}

/// The campaign's extremes (seed 7, σ = 2 mm): the largest roll of a first load out of neutral
/// around each atlas, 48.3° (identified, #135) and 41.3° (literature, #38), through free play
/// that Newton from neutral cannot cross.
#[test]
fn the_largest_free_play_rolls_of_the_campaign_are_crossed() {
    let experiment = talus::experiment::Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    for (atlas, index, at_least_deg) in
        [("atlas_geometry/borucka2019-identified.toml", 135, 48.0), ("atlas_geometry/borucka2019.toml", 38, 41.0)]
    {
        let base = talus::geometry::atlas::Atlas::from_file(root().join(atlas)).unwrap();
        let mut e = experiment.clone();
        e.atlas = campaign::perturbed(&base, 2.0, 7, index);
        let r = talus::experiment::run_experiment(&e, &talus::statics::equilibrium::EquilibriumSolver::new()).unwrap();
        assert!(r.failures().is_empty(), "{atlas} #{index}: {:?}", r.failures());
        let roll = r
            .simulations
            .iter()
            .flat_map(|s| &s.sweep.points)
            .filter(|p| p.m_ext_nm.abs() == 0.008 || p.m_ext_nm.abs() == 0.2)
            .map(|p| p.q[0].abs().to_degrees())
            .fold(0.0, f64::max);
        assert!(roll > at_least_deg, "{atlas} #{index}: {roll}");
    }
}

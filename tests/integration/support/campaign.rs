//! The statics campaign: perturbed atlases through the paper's simulations, every load judged
//! against the independent reduced scan. Shared by tests/integration/statics_campaign.rs (1 000 atlases)
//! and examples/statics_campaign.rs (any number).

use std::path::Path;

use talus::experiment::{run_experiment, Experiment};
use talus::geometry::atlas::Atlas;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::residual_l1;
use talus::statics::sweep::Sweep;

use super::reduced_scan::{ReducedScan, STEP_RAD};

/// Counts over a campaign.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    pub atlases: usize,
    /// Perturbed atlases the atlas validation refused, or whose calibration failed.
    pub refused: usize,
    pub steps: usize,
    pub accepted: usize,
    /// Steps at which the scan finds an equilibrium.
    pub with_equilibrium: usize,
    /// ... and that the solver did not accept: must be 0.
    pub missed: usize,
    /// Steps with no equilibrium by the scan.
    pub without_equilibrium: usize,
    /// Accepted steps whose residual, recomputed, is not below 1e-10: must be 0.
    pub bad_residual: usize,
    /// Accepted steps off the first root downhill from the previous equilibrium: must be 0.
    pub off_path: usize,
    /// Accepted moment-controlled steps away from neutral that are not stable: must be 0.
    pub unstable: usize,
    /// Steps solved by the reduced-moment scan rather than Newton.
    pub bracketed: usize,
    pub snaps: usize,
    /// Grid points the reference could not balance, within ±90° and beyond (where the
    /// ligaments carry ~1e14 N).
    pub unbalanced_within_90: usize,
    pub unbalanced_beyond_90: usize,
    /// Largest rotation of a first load out of neutral [deg], and its atlas.
    pub largest_first_roll_deg: f64,
    pub largest_first_roll_atlas: u64,
    /// (atlas index, what) of every defect, for regression tests.
    pub defects: Vec<(u64, String)>,
}

/// The campaign's own generator: SplitMix64 (Steele, Lea & Flood 2014) with Box–Muller
/// deviates, frozen here as test data, since the campaign's atlases and the indices its
/// regression tests name were drawn from it (talus's own generator may change).
pub struct Draws(u64);

impl Draws {
    /// The generator of item `index` of a campaign seeded `seed`.
    pub fn for_item(seed: u64, index: u64) -> Draws {
        let mut g = Draws(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        g.next_u64();
        g
    }
    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A uniform deviate in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The atlas with every attachment coordinate shifted by a Gaussian of σ [mm], a pure function
/// of (seed, index).
pub fn perturbed(base: &Atlas, sigma: f64, seed: u64, index: u64) -> Atlas {
    let mut rng = Draws::for_item(seed, index);
    let mut a = base.clone();
    for l in &mut a.ligaments {
        for k in 0..3 {
            l.tfs[k] += sigma * rng.gaussian();
            l.tcs[k] += sigma * rng.gaussian();
        }
    }
    a
}

/// Judges one sweep against the scan of its model.
fn judge(
    index: u64,
    name: &str,
    sweep: &Sweep,
    scan: &ReducedScan,
    model: &talus::statics::model::PlanarModel,
    t: &mut Tally,
) {
    let loads: Vec<f64> = sweep.points.iter().map(|p| p.m_ext_nm).collect();
    let mut up: Vec<usize> = (0..loads.len()).filter(|&i| loads[i] >= 0.0).collect();
    let mut down: Vec<usize> = (0..loads.len()).filter(|&i| loads[i] < 0.0).collect();
    up.sort_by(|&a, &b| loads[a].total_cmp(&loads[b]));
    down.sort_by(|&a, &b| loads[b].total_cmp(&loads[a]));
    let defect = |t: &mut Tally, what: String| t.defects.push((index, format!("{name}: {what}")));
    for branch in [up, down] {
        let mut previous = (0.0f64, 0.0f64);
        for i in branch {
            let p = &sweep.points[i];
            t.steps += 1;
            let exists = !scan.roots(p.m_ext_nm).is_empty();
            if exists {
                t.with_equilibrium += 1;
            } else {
                t.without_equilibrium += 1;
            }
            if !p.accepted {
                if exists {
                    t.missed += 1;
                    defect(
                        t,
                        format!(
                            "{} N*m not accepted ({:?}) though the scan finds an equilibrium",
                            p.m_ext_nm, p.reason
                        ),
                    );
                }
                continue;
            }
            t.accepted += 1;
            if p.method == talus::statics::equilibrium::Method::Bracketing {
                t.bracketed += 1;
            }
            if residual_l1(&model.residual(&p.q, &talus::statics::model::PlanarLoad::moment(p.m_ext_nm))) >= 1e-10 {
                t.bad_residual += 1;
                defect(
                    t,
                    format!(
                        "{} N*m accepted with residual {:e}",
                        p.m_ext_nm,
                        residual_l1(&model.residual(&p.q, &talus::statics::model::PlanarLoad::moment(p.m_ext_nm)))
                    ),
                );
            }
            if p.m_ext_nm != 0.0 && !p.stability().is_some_and(|s| s.stable()) {
                t.unstable += 1;
                defect(t, format!("{} N*m accepted unstable {:?}", p.m_ext_nm, p.stability()));
            }
            if previous.0 == 0.0 && p.m_ext_nm != 0.0 && p.q[0].abs().to_degrees() > t.largest_first_roll_deg {
                (t.largest_first_roll_deg, t.largest_first_roll_atlas) = (p.q[0].abs().to_degrees(), index);
            }
            if p.m_ext_nm != previous.0 {
                match scan.first_root_from(previous.1, previous.0, p.m_ext_nm) {
                    Some((lo, hi)) if p.q[0] >= lo - STEP_RAD && p.q[0] <= hi + STEP_RAD => {}
                    expected => {
                        t.off_path += 1;
                        defect(
                            t,
                            format!("{} N*m at theta {} rad, first root downhill in {expected:?}", p.m_ext_nm, p.q[0]),
                        );
                    }
                }
            }
            previous = (p.m_ext_nm, p.q[0]);
        }
    }
    t.snaps += sweep.snaps.len();
}

/// Runs `count` atlases perturbed by σ around `base` through `experiment`'s simulations.
pub fn campaign(experiment: &Path, base: &Path, sigma: f64, seed: u64, count: u64) -> Tally {
    let mut experiment = Experiment::from_file(experiment).expect("experiment");
    let base = Atlas::from_file(base).expect("atlas");
    let solver = EquilibriumSolver::new();
    let mut t = Tally::default();
    for index in 0..count {
        t.atlases += 1;
        let atlas = perturbed(&base, sigma, seed, index);
        if atlas.validate(Path::new("perturbed")).is_err() {
            t.refused += 1;
            continue;
        }
        experiment.atlas = atlas;
        let Ok(result) = run_experiment(&experiment, &solver) else {
            t.refused += 1;
            continue;
        };
        let mut scans: Vec<(usize, ReducedScan)> = Vec::new();
        for sim in &result.simulations {
            if !scans.iter().any(|(c, _)| *c == sim.calibration) {
                let scan = ReducedScan::of(&sim.model);
                for deg in scan.unbalanced_deg() {
                    if deg.abs() <= 90.0 {
                        t.unbalanced_within_90 += 1;
                        t.defects.push((index, format!("reference scan unbalanced at {deg} deg")));
                    } else {
                        t.unbalanced_beyond_90 += 1;
                    }
                }
                scans.push((sim.calibration, scan));
            }
            let scan = &scans.iter().find(|(c, _)| *c == sim.calibration).expect("scanned").1;
            judge(index, &sim.spec.name, &sim.sweep, scan, &sim.model, &mut t);
        }
    }
    t
}

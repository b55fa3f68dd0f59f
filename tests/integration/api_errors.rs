//! The public API on invalid input: a seeded campaign of 2 000 cases over every validating
//! entry point (constructors of cables, contacts and planar models, sweeps, the census,
//! calibration settings, fitted models, solver builders). Each case is built valid and then,
//! half of the time, given exactly one inadmissible value chosen by the generator; the expected
//! outcome (Ok or Err) is decided by that choice, never by the code under test. A panic fails
//! the case like a wrong outcome does.

use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::Vector2;
use talus::calibration::ligament::FitStatus;
use talus::calibration::{Bound, Fixed, LawParam, Tie};
use talus::equilibrium::Newton as _;
use talus::model::cable::Cable;
use talus::model::contact::Contact;
use talus::solver::lm::LevenbergMarquardt;
use talus::statics::sweep::Census;
use talus::{angle_sweep, calibrate, sweep, AngleSweepSpec, Atlas, CalibrationSettings, EquilibriumSolver};
use talus::{FittedModel, Law, PlanarModel, SweepSpec};

/// xorshift64*: the campaign's own generator, independent of talus's.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A value no finite-and-positive rule admits.
    fn not_positive(&mut self) -> f64 {
        [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, -self.uniform(1e-12, 1e3)][self.below(6)]
    }
    /// A value no finite-and-non-negative rule (the LM tolerances, 0 as in MINPACK) admits.
    fn negative_or_not_finite(&mut self) -> f64 {
        [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -self.uniform(1e-12, 1e3)][self.below(4)]
    }
    fn not_finite(&mut self) -> f64 {
        [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][self.below(3)]
    }
}

fn atlas() -> Atlas {
    Atlas::from_file(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019.toml")).unwrap()
}

/// One case: what it calls, whether it was made invalid, and the outcome (Ok = true).
fn case(rng: &mut Rng, atlas: &Atlas, fitted: &FittedModel, model: &PlanarModel) -> (String, bool, bool) {
    let invalid = rng.below(2) == 1;
    let kind = rng.below(9);
    let v2 = |rng: &mut Rng| Vector2::new(rng.uniform(-40.0, 40.0), rng.uniform(-40.0, 40.0));
    match kind {
        0 => {
            let (mut tfs, mut tcs) = (v2(rng), v2(rng));
            tcs += Vector2::new(5.0, 0.0); // never within 1e-3 mm of tfs unless made so
            tcs = if (tcs - tfs).norm() < 1.0 { tfs + Vector2::new(3.0, 0.0) } else { tcs };
            let mut params = [rng.uniform(0.1, 500.0), rng.uniform(0.1, 80.0)];
            let what = if invalid {
                match rng.below(4) {
                    0 => {
                        tfs[rng.below(2)] = rng.not_finite();
                        "non-finite attachment"
                    }
                    1 => {
                        tcs = tfs + Vector2::new(rng.uniform(-5e-4, 5e-4), rng.uniform(-5e-4, 5e-4));
                        "coincident attachments"
                    }
                    _ => {
                        params[rng.below(2)] = rng.not_positive();
                        "A or B not positive"
                    }
                }
            } else {
                "valid"
            };
            (format!("Cable::new, {what}"), invalid, Cable::new("X", tfs, tcs, Law::Funk, params).is_ok())
        }
        1 => {
            let r_b = rng.uniform(1.0, 30.0);
            let mut r = [rng.uniform(r_b * 1.001, r_b * 2.0), r_b, rng.uniform(0.1, 1e4), rng.uniform(0.0, 0.499)];
            let mut centre = Vector2::zeros();
            let what = if invalid {
                match rng.below(5) {
                    0 => {
                        r[1] = rng.not_positive();
                        "r_b not positive"
                    }
                    1 => {
                        r[0] = r[1] * rng.uniform(0.0, 1.0);
                        "r_a <= r_b"
                    }
                    2 => {
                        r[2] = rng.not_positive();
                        "E not positive"
                    }
                    3 => {
                        r[3] = [rng.uniform(-1.0, -1e-9), rng.uniform(0.5, 2.0), f64::NAN][rng.below(3)];
                        "nu outside [0, 0.5)"
                    }
                    _ => {
                        centre[rng.below(2)] = rng.not_finite();
                        "non-finite centre"
                    }
                }
            } else {
                "valid"
            };
            let c = Contact::new("c", centre, Vector2::zeros(), r[0], r[1], r[2], r[3]);
            (format!("Contact::new, {what}"), invalid, c.is_ok())
        }
        2 => {
            let mut params: Vec<[f64; 2]> = fitted.fits().iter().map(|l| [l.a, l.b]).collect();
            let mut atlas = atlas.clone();
            let what = if invalid {
                match rng.below(3) {
                    0 => {
                        let n = params.len();
                        params.truncate(rng.below(n));
                        if rng.below(2) == 1 {
                            params.extend(std::iter::repeat_n([1.0, 1.0], n + 1));
                        }
                        "wrong number of [A, B]"
                    }
                    1 => {
                        let k = rng.below(params.len());
                        params[k][rng.below(2)] = rng.not_positive();
                        "A or B not positive"
                    }
                    _ => {
                        let k = rng.below(atlas.ligaments.len());
                        atlas.ligaments[k].tfs[rng.below(3)] = rng.not_finite();
                        "non-finite atlas coordinate"
                    }
                }
            } else {
                "valid"
            };
            (format!("PlanarModel::new, {what}"), invalid, PlanarModel::new(&atlas, Law::Funk, &params).is_ok())
        }
        3 => {
            let from = rng.uniform(-5.0, 0.0);
            let mut spec = SweepSpec { from_nm: from, to_nm: from + rng.uniform(0.01, 5.0), steps: 2 + rng.below(8) };
            let what = if invalid {
                match rng.below(4) {
                    0 => {
                        spec.steps = [0, 1, 1_000_001, usize::MAX][rng.below(4)];
                        "steps outside 2..=1e6"
                    }
                    1 => {
                        spec.to_nm = spec.from_nm - rng.uniform(0.0, 1.0);
                        "to <= from"
                    }
                    2 => {
                        spec.from_nm = rng.not_finite();
                        "non-finite from"
                    }
                    _ => {
                        spec.to_nm = rng.not_finite();
                        "non-finite to"
                    }
                }
            } else {
                "valid"
            };
            (format!("sweep, {what}"), invalid, sweep(model, &spec, &EquilibriumSolver::new()).is_ok())
        }
        4 => {
            let from = rng.uniform(-20.0, 0.0);
            let mut spec =
                AngleSweepSpec { from_deg: from, to_deg: from + rng.uniform(0.1, 20.0), steps: 2 + rng.below(5) };
            let what = if invalid {
                match rng.below(3) {
                    0 => {
                        spec.steps = [0, 1, 1_000_001][rng.below(3)];
                        "steps outside 2..=1e6"
                    }
                    1 => {
                        spec.from_deg = [rng.uniform(-1e4, -180.001), f64::NAN, f64::NEG_INFINITY][rng.below(3)];
                        "from outside -180..180"
                    }
                    _ => {
                        spec.to_deg = spec.from_deg;
                        "to = from"
                    }
                }
            } else {
                "valid"
            };
            (format!("angle_sweep, {what}"), invalid, angle_sweep(model, &spec, &EquilibriumSolver::new()).is_ok())
        }
        5 => {
            let half = if invalid {
                [rng.not_positive(), rng.uniform(180.001, 1e300)][rng.below(2)]
            } else {
                rng.uniform(0.5, 5.0)
            };
            (
                format!("Census::of({half})"),
                invalid,
                Census::of(model, &talus::statics::model::PlanarLoad::default(), half).is_ok(),
            )
        }
        6 => {
            let mut settings = CalibrationSettings::default();
            let names: Vec<String> = atlas.ligaments.iter().map(|l| l.name.clone()).collect();
            let what = if invalid {
                match rng.below(7) {
                    0 => {
                        settings.displacements_mm.clear();
                        "no displacement"
                    }
                    1 => {
                        let k = rng.below(settings.displacements_mm.len());
                        settings.displacements_mm[k][rng.below(3)] = rng.not_finite();
                        "non-finite displacement"
                    }
                    2 => {
                        settings
                            .tied
                            .push(Tie { parameter: LawParam::B, ligaments: vec![names[0].clone(), "NOPE".into()] });
                        "tie naming no ligament"
                    }
                    3 => {
                        settings.tied.push(Tie {
                            parameter: LawParam::A,
                            ligaments: vec![names[rng.below(names.len())].clone()],
                        });
                        "tie of one ligament"
                    }
                    4 => {
                        settings.fixed.push(Fixed {
                            ligament: "NOPE".into(),
                            parameter: LawParam::A,
                            value: Some(1.0),
                        });
                        "fixed naming no ligament"
                    }
                    5 => {
                        let lower = rng.uniform(-1.0, 10.0);
                        settings.bounds.b = Bound { lower: Some(lower), upper: Some(lower - rng.uniform(0.0, 1.0)) };
                        "bounds lower >= upper"
                    }
                    _ => {
                        settings.solver.ftol = rng.negative_or_not_finite();
                        "ftol negative or not finite"
                    }
                }
            } else {
                "valid"
            };
            (format!("calibrate, {what}"), invalid, calibrate(atlas, &settings).is_ok())
        }
        7 => {
            let settings = CalibrationSettings::default();
            let mut calibration = calibrate(atlas, &settings).unwrap();
            if invalid {
                let k = rng.below(calibration.fits.len());
                calibration.fits[k].status = [FitStatus::NotConverged, FitStatus::NonPhysical][rng.below(2)];
            }
            ("FittedModel::new".to_string(), invalid, FittedModel::new(atlas, &settings, &calibration).is_ok())
        }
        _ => {
            let v = if invalid { rng.not_positive() } else { rng.uniform(1e-14, 1.0) };
            let ok = match rng.below(5) {
                0 => EquilibriumSolver::new().with_tolerance(v).is_ok(),
                1 => EquilibriumSolver::new().with_max_step(v, 1.0).is_ok(),
                2 => EquilibriumSolver::new()
                    .with_max_iterations(if invalid { 0 } else { 1 + rng.below(99) as u32 })
                    .is_ok(),
                3 => {
                    LevenbergMarquardt::new().with_ftol(if invalid { rng.negative_or_not_finite() } else { v }).is_ok()
                }
                _ => LevenbergMarquardt::new().with_max_evaluations(if invalid { 0 } else { 1 }).is_ok(),
            };
            (format!("solver builder with {v}"), invalid, ok)
        }
    }
}

#[test]
fn every_invalid_input_is_an_err_and_every_valid_one_ok_never_a_panic() {
    let atlas = atlas();
    let settings = CalibrationSettings::default();
    let fitted = FittedModel::new(&atlas, &settings, &calibrate(&atlas, &settings).unwrap()).unwrap();
    let model = PlanarModel::from_fitted(&fitted).unwrap();
    let mut rng = Rng(0x7A1C_5EED);
    let mut wrong = Vec::new();
    let (mut errs, mut oks) = (0, 0);
    for i in 0..2000 {
        let mut inner = Rng(rng.next() | 1);
        match catch_unwind(AssertUnwindSafe(|| case(&mut inner, &atlas, &fitted, &model))) {
            Ok((what, invalid, ok)) => {
                if ok == invalid {
                    wrong.push(format!("case {i}: {what}: {}", if ok { "Ok" } else { "Err" }));
                }
                if ok {
                    oks += 1
                } else {
                    errs += 1
                }
            }
            Err(_) => wrong.push(format!("case {i}: panicked")),
        }
    }
    assert!(wrong.is_empty(), "{} of 2000 cases wrong:\n{}", wrong.len(), wrong.join("\n"));
    assert!(errs > 800 && oks > 800, "{errs} Err, {oks} Ok");
}

//! Identities of the whole pipeline on the bundled atlas: neutral equilibrium, mirror symmetry,
//! translation invariance, a sagittal ligament, honest failure marking.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix2, Vector2};
use talus::calibration::ligament::FitStatus;
use talus::calibration::{calibrate, CalibrationSettings};
use talus::equilibrium::Newton as _;
use talus::geometry::atlas::Atlas;
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep, Sweep, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bundled() -> Atlas {
    Atlas::from_file(root().join("atlas_geometry/borucka2019.toml")).unwrap()
}

fn calibrated_sweep(atlas: &Atlas, spec: &SweepSpec) -> (PlanarModel, Sweep) {
    let settings = CalibrationSettings::default();
    let c = calibrate(atlas, &settings).unwrap();
    let model = PlanarModel::new(atlas, settings.law, &c.params()).expect("a valid model");
    let s = sweep(&model, spec, &EquilibriumSolver::new()).expect("a valid sweep");
    (model, s)
}

const SPEC: SweepSpec = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 21 };

#[test]
fn every_step_of_the_paper_ranges_is_accepted_and_m0_is_neutral() {
    for spec in [SweepSpec { from_nm: -0.2, to_nm: 0.2, steps: 51 }, SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 }]
    {
        let (model, s) = calibrated_sweep(&bundled(), &spec);
        assert!(s.failed_loads().is_empty(), "{:?}", s.failed_loads());
        let zero = &s.points[25];
        assert_eq!(zero.m_ext_nm, 0.0);
        assert_eq!(zero.q, nalgebra::Vector3::zeros());
        assert_eq!(zero.residual_l1, 0.0);
        for p in &s.points {
            assert!(p.residual_l1 < 1e-10);
            assert!(
                talus::statics::model::residual_l1(
                    &model.residual(&p.q, &talus::statics::model::PlanarLoad::moment(p.m_ext_nm))
                ) < 1e-10
            );
        }
        // Monotone: more plantarflexion moment, more plantarflexion (θ about z decreases).
        for w in s.points.windows(2) {
            assert!(w[1].q[0] < w[0].q[0], "θ not monotone at {} N·m", w[1].m_ext_nm);
        }
    }
}

fn mirror(atlas: &Atlas) -> Atlas {
    let mut m = atlas.clone();
    for l in &mut m.ligaments {
        l.tfs[0] = -l.tfs[0];
        l.tcs[0] = -l.tcs[0];
    }
    for c in &mut m.contacts {
        c.tfs_center[0] = -c.tfs_center[0];
        c.tcs_center[0] = -c.tcs_center[0];
    }
    m
}

#[test]
fn mirror_symmetry_x_to_minus_x_with_m_to_minus_m() {
    let atlas = bundled();
    let (_, s) = calibrated_sweep(&atlas, &SPEC);
    let (_, sm) = calibrated_sweep(&mirror(&atlas), &SPEC);
    let n = s.points.len();
    for i in 0..n {
        let (p, q) = (&s.points[i], &sm.points[n - 1 - i]);
        assert_eq!(p.m_ext_nm, -q.m_ext_nm);
        assert!((p.q[0] + q.q[0]).abs() < 1e-9, "θ at {}", p.m_ext_nm);
        assert!((p.q[1] + q.q[1]).abs() < 1e-9, "px at {}", p.m_ext_nm);
        assert!((p.q[2] - q.q[2]).abs() < 1e-9, "py at {}", p.m_ext_nm);
    }
}

#[test]
fn translating_the_whole_atlas_moves_p_by_i_minus_r_times_c() {
    let atlas = bundled();
    let c = [3.0, -7.5, 2.0];
    let mut moved = atlas.clone();
    let shift = |v: &mut [f64; 3]| v.iter_mut().zip(c).for_each(|(x, d)| *x += d);
    for l in &mut moved.ligaments {
        shift(&mut l.tfs);
        shift(&mut l.tcs);
    }
    for p in &mut moved.contacts {
        shift(&mut p.tfs_center);
        shift(&mut p.tcs_center);
    }
    let (_, s) = calibrated_sweep(&atlas, &SPEC);
    let (_, sm) = calibrated_sweep(&moved, &SPEC);
    for (p, q) in s.points.iter().zip(&sm.points) {
        let (sn, cs) = p.q[0].sin_cos();
        let r = Matrix2::new(cs, -sn, sn, cs);
        let expected = Vector2::new(p.q[1], p.q[2]) + (Matrix2::identity() - r) * Vector2::new(c[0], c[1]);
        assert!((p.q[0] - q.q[0]).abs() < 1e-9, "θ at {}", p.m_ext_nm);
        assert!((Vector2::new(q.q[1], q.q[2]) - expected).norm() < 1e-8, "p at {}", p.m_ext_nm);
    }
}

#[test]
fn a_ligament_in_a_sagittal_plane_fits_back_to_its_literature_values() {
    let mut atlas = bundled();
    let l = &mut atlas.ligaments[2];
    l.tcs[2] = l.tfs[2];
    let (a, b) = (l.a, l.b);
    atlas.validate(Path::new("test")).unwrap();
    let c = calibrate(&atlas, &CalibrationSettings::default()).unwrap();
    let fit = &c.fits[2];
    assert!((fit.a - a).abs() <= 1e-12 * a && (fit.b - b).abs() <= 1e-12 * b, "{fit:?}");
    assert!(fit.rms_residual_n < 1e-12);
    for p in &c.targets.ligaments[2].points {
        assert!((p.strain_3d - p.strain_2d).abs() < 1e-15 && (p.force_3d - p.force_3d_sag).abs() < 1e-12);
    }
}

#[test]
fn bundled_calibration_reports_what_the_points_determine() {
    let c = calibrate(&bundled(), &CalibrationSettings::default()).unwrap();
    assert!((c.targets.mean_peak_force_3d() - 374.92).abs() < 0.05, "{}", c.targets.mean_peak_force_3d());
    for f in &c.fits {
        assert!(f.termination.converged, "{f:?}");
        let expected = if f.n_taut == 2 { FitStatus::ExactlyDetermined } else { FitStatus::Determined };
        assert_eq!(f.status, expected, "{}", f.name);
        assert!(f.a > 0.0 && f.b > 0.0);
    }
}

#[test]
fn a_step_that_cannot_converge_is_marked_not_hidden() {
    let atlas = bundled();
    let c = calibrate(&atlas, &CalibrationSettings::default()).unwrap();
    let model = PlanarModel::new(&atlas, talus::model::law::Law::Funk, &c.params()).expect("a valid model");
    let strict = EquilibriumSolver::new().with_tolerance(1e-300).unwrap();
    let s = sweep(&model, &SweepSpec { from_nm: -1.0, to_nm: 1.0, steps: 3 }, &strict).expect("a valid sweep");
    assert_eq!(s.failed_loads(), vec![-1.0, 1.0]);
    assert!(s.points[1].accepted, "M = 0 is exactly neutral");
    assert!(s.points[0].residual_l1 > 0.0 && s.points[0].reason.is_some(), "{:?}", s.points[0]);
}

/// SciPy 1.x `least_squares(method='lm')` (MINPACK) with the analytic Jacobian and all tolerances
/// at 1e-15, on this atlas's targets.csv, from the literature start: an independent reference.
const SCIPY_MINPACK_FITS: [(&str, f64, f64); 6] = [
    ("ATT", 0.22764548505852267, 27.102152807698836),
    ("TC", 0.26940387947869204, 31.56947969940591),
    ("PTT", 0.23251808134753404, 28.061489243018237),
    ("ATF", 0.1693949068791309, 17.99565004316193),
    ("CF", 0.28486977179895984, 34.31045071164208),
    ("PTF", 0.09002020303339131, 9.077789061414828),
];

#[test]
fn bundled_calibration_matches_scipy_minpack() {
    let c = calibrate(&bundled(), &CalibrationSettings::default()).unwrap();
    for (fit, (name, a, b)) in c.fits.iter().zip(SCIPY_MINPACK_FITS) {
        assert_eq!(fit.name, name);
        assert!((fit.a - a).abs() <= 1e-11 * a, "{name}: A = {} vs SciPy {a}", fit.a);
        assert!((fit.b - b).abs() <= 1e-11 * b, "{name}: B = {} vs SciPy {b}", fit.b);
        assert!(fit.evaluations <= 20, "{name}: {} evaluations", fit.evaluations);
    }
}

#[test]
fn tied_and_fixed_parameters_in_a_calibration() {
    use talus::calibration::{Fixed, LawParam, Tie};
    let atlas = bundled();
    let settings = CalibrationSettings {
        tied: vec![Tie { parameter: LawParam::B, ligaments: vec!["ATT".into(), "TC".into(), "ATF".into()] }],
        fixed: vec![Fixed { ligament: "PTF".into(), parameter: LawParam::B, value: None }],
        ..CalibrationSettings::default()
    };
    settings.validate(&atlas, Path::new("exp.toml")).unwrap();
    let c = calibrate(&atlas, &settings).unwrap();
    let (att, tc, atf, ptf) = (&c.fits[0], &c.fits[1], &c.fits[3], &c.fits[5]);
    assert_eq!((att.b, tc.b), (atf.b, atf.b), "one B for the tie");
    assert_eq!(att.parameters, vec!["ATT.A", "TC.A", "ATF.A", "B"]);
    assert_eq!((att.statistics.n, att.statistics.p), (9, 4));
    assert_eq!(att.tied_with, vec!["TC".to_string(), "ATF".to_string()]);
    assert_eq!(ptf.b, 34.62);
    assert_eq!(ptf.fixed, vec!["B".to_string()]);
    // One free parameter and two taut points: determined, with a standard error for A only.
    assert_eq!(ptf.status, FitStatus::Determined);
    assert!(ptf.std_error_a.is_some() && ptf.std_error_b.is_none() && ptf.correlation_ab.is_none());

    let bad = CalibrationSettings {
        tied: vec![Tie { parameter: LawParam::B, ligaments: vec!["ATT".into(), "XYZ".into()] }],
        ..CalibrationSettings::default()
    };
    let e = bad.validate(&atlas, Path::new("exp.toml")).unwrap_err().to_string();
    assert!(e.contains("exp.toml") && e.contains("tied[0].ligaments") && e.contains("XYZ"), "{e}");
}

#[test]
fn fitted_json_round_trips_with_its_report() {
    let atlas = bundled();
    let settings = CalibrationSettings::default();
    let c = calibrate(&atlas, &settings).unwrap();
    let fitted = talus::calibration::fitted::FittedModel::new(&atlas, &settings, &c).expect("usable fits");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fitted.json");
    std::fs::write(&path, fitted.to_json()).unwrap();
    let back = talus::calibration::fitted::FittedModel::from_file(&path).unwrap();
    assert!(back == fitted, "fitted.json does not read back bit for bit");
    let att = &back.fits()[0];
    assert!(att.std_error_a.unwrap() > 0.0 && att.correlation_ab.unwrap() < -0.99);
}

#[test]
fn an_experiment_reuses_unchanged_fits_and_gets_the_same_calibration() {
    let experiment = talus::experiment::Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    let result = talus::experiment::run_experiment(&experiment, &EquilibriumSolver::new()).unwrap();
    let sim3 = &experiment.file.simulations[2];
    let modified = experiment.modified_atlas(sim3).unwrap();
    let direct = calibrate(&modified, &experiment.calibration_settings()).unwrap();
    let reused = &result.calibrations[result.simulations[2].calibration].calibration;
    assert_eq!(reused.fits, direct.fits);
    assert_eq!(reused.targets, direct.targets);
}

/// Every bundled experiment, written back as TOML (what Python's `talus.Experiment.to_toml`
/// gives), reads as the same experiment: the same fields, the same atlas, the same checks.
#[test]
fn every_bundled_experiment_round_trips_through_its_toml() {
    use talus::experiment::{Experiment, ExperimentFile};
    let mut seen = 0;
    let folders = [root().join("experiments"), root().join("tests/data")];
    for path in folders.iter().flat_map(|f| std::fs::read_dir(f).unwrap()).map(|e| e.unwrap().path()) {
        let Ok(experiment) = Experiment::from_file(&path) else { continue }; // a study or identification file
        let text = experiment.file.to_toml_string();
        let file: ExperimentFile = talus::error::parse_toml(&text, &path, "experiment TOML").unwrap();
        assert_eq!(file, experiment.file, "{}", path.display());
        let again = Experiment::from_experiment_file(file, &path).unwrap();
        assert_eq!(again, experiment, "{}", path.display());
        seen += 1;
    }
    assert!(seen >= 8, "{seen} experiments"); // 6 bundled, 2 of the tests' own
}

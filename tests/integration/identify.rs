//! Identification recovers a known geometry from its own outcomes, scalar and curve targets,
//! and reports what the targets leave undetermined.

use std::path::{Path, PathBuf};

use talus::experiment::output::Output;
use talus::experiment::perturbed::perturbed_outputs;
use talus::experiment::Experiment;
use talus::identify::{identify, Identification};
use talus::statics::equilibrium::EquilibriumSolver;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn truth(outputs: &[&str]) -> Vec<f64> {
    truth_at(outputs, 0.8)
}

/// The outputs with PTT's TFS attachment moved `shift` mm in y.
fn truth_at(outputs: &[&str], shift: f64) -> Vec<f64> {
    let experiment = Experiment::from_file(root().join("experiments/study_base.toml")).unwrap();
    let outs: Vec<Output> = outputs.iter().map(|o| o.parse().unwrap()).collect();
    perturbed_outputs(&experiment, &["PTT.tfs.y".parse().unwrap()], &[shift], &outs, &EquilibriumSolver::new())
        .unwrap()
        .complete()
        .unwrap()
}

fn write(dir: &Path, body: &str) -> PathBuf {
    let path = dir.join("id.toml");
    let head = format!(
        "name = \"synthetic\"\nexperiment = {:?}\nwrite_atlas = \"identified.toml\"\n[[parameter]]\npattern = \"PTT.tfs.y\"\nbound = 3.0\n",
        root().join("experiments/study_base.toml").to_str().unwrap()
    );
    std::fs::write(&path, head + body).unwrap();
    path
}

/// The two scalar targets of the synthetic identification.
const SCALARS: [&str; 2] = ["sim2.dorsiflexion_deg", "sim2.peak_force_dorsi_n.PTT"];

/// An identification of PTT.tfs.y from [`SCALARS`] at the truth, its file in `dir`.
fn scalar_identification(dir: &Path) -> (Identification, Vec<f64>) {
    let values = truth(&SCALARS);
    let body: String =
        SCALARS.iter().zip(&values).map(|(n, v)| format!("[[target]]\noutput = \"{n}\"\nvalue = {v}\n")).collect();
    (Identification::from_file(write(dir, &body)).unwrap(), values)
}

#[test]
fn recovers_a_known_shift_from_scalar_targets() {
    let names = SCALARS;
    let dir = tempfile::tempdir().unwrap();
    let (id, values) = scalar_identification(dir.path());
    let (report, atlas) = identify(&id).unwrap();
    let shift = report.parameters[0].shift;
    assert!((shift - 0.8).abs() < 1e-4, "shift {shift}: {report:?}");
    assert!(report.objective_end < 1e-8 && report.objective_start > report.objective_end);
    assert!(report.rms_relative_identified < 1e-5);
    assert!((atlas.ligaments[2].tfs[1] - (8.36 + 0.8)).abs() < 1e-4);
    assert!(atlas.meta.source.starts_with("Identified by `talus identify"), "{}", atlas.meta.source);
    // One parameter, two targets: fully determined.
    assert!(report.identifiability.undetermined.is_empty(), "{:?}", report.identifiability);
    assert_eq!(report.identifiability.singular_values.len(), 1);
    // The Laplace posterior sd is 1/|dr/dx|: the residuals' sensitivity by central differences
    // of the outputs themselves, independently of identify's forward-difference Jacobian.
    let h = 1e-3;
    let (up, down) = (truth_at(&names, 0.8 + h), truth_at(&names, 0.8 - h));
    let norm: f64 = up
        .iter()
        .zip(&down)
        .zip(&values)
        .map(|((u, d), v)| ((u - d) / (2.0 * h) / v.abs()).powi(2))
        .sum::<f64>()
        .sqrt();
    let sd = report.parameters[0].posterior_sd.expect("determined");
    assert!((sd * norm - 1.0).abs() < 1e-3, "sd {sd} against {}", 1.0 / norm);
}

#[test]
fn the_exact_jacobian_at_the_point_just_evaluated_reuses_its_run() {
    use argmin::core::Jacobian;
    use nalgebra::DVector;
    let dir = tempfile::tempdir().unwrap();
    let problem = scalar_identification(dir.path()).0.problem;
    let x = DVector::from_vec(vec![0.3]);
    problem.outputs(x.as_slice()).unwrap();
    let runs = problem.pipeline_runs();
    let reused = problem.jacobian(&x).unwrap();
    assert_eq!(problem.pipeline_runs(), runs, "the residuals' run serves the Jacobian");
    // A clone starts without a last run: it runs the pipeline again, to the same bits.
    let fresh = problem.clone().jacobian(&x).unwrap();
    assert_eq!(problem.pipeline_runs(), runs + 1);
    assert_eq!(reused.as_slice(), fresh.as_slice());
    // Another point, even the next double, is another run.
    problem.jacobian(&DVector::from_vec(vec![0.3_f64.next_up()])).unwrap();
    assert_eq!(problem.pipeline_runs(), runs + 2);
}

#[test]
fn recovers_a_known_shift_from_a_moment_angle_curve() {
    let loads = [-5.0, -3.0, -1.0, 1.0, 3.0, 5.0];
    let names: Vec<String> = loads.iter().map(|m| format!("sim2.theta_deg_at.{m}")).collect();
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let theta = truth(&refs);
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("m_ext_nm,theta_deg\n");
    for (m, t) in loads.iter().zip(&theta) {
        csv.push_str(&format!("{m},{t}\n"));
    }
    std::fs::write(dir.path().join("curve.csv"), csv).unwrap();
    let id = Identification::from_file(write(
        dir.path(),
        "[[curve]]\nfile = \"curve.csv\"\nsimulation = \"sim2\"\nscale = 0.1\n",
    ))
    .unwrap();
    let (report, _) = identify(&id).unwrap();
    assert!((report.parameters[0].shift - 0.8).abs() < 1e-3, "{:?}", report.parameters[0]);
    assert_eq!(report.targets.len(), 6);
}

#[test]
fn a_target_the_parameters_cannot_move_is_undetermined_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    // PTT's TFS y does not touch ATF's frontal angle: the sensitivity is zero.
    let id = Identification::from_file(write(dir.path(), "[[target]]\noutput = \"frontal_angle.ATF\"\nvalue = 3.0\n"))
        .unwrap();
    let (report, _) = identify(&id).unwrap();
    assert!(!report.identifiability.undetermined.is_empty(), "{:?}", report.identifiability);
    assert_eq!(report.parameters[0].posterior_sd, None, "nothing determines it");
    // With a prior, the prior alone determines it: the posterior sd is the prior's σ.
    let id = Identification::from_file(write(
        dir.path(),
        "prior_sigma = 0.7\n[[target]]\noutput = \"frontal_angle.ATF\"\nvalue = 3.0\n",
    ))
    .unwrap();
    let (report, _) = identify(&id).unwrap();
    let sd = report.parameters[0].posterior_sd.expect("the prior determines it");
    assert!((sd - 0.7).abs() < 1e-6, "{sd}");
    let e =
        Identification::from_file(write(dir.path(), "[[target]]\noutput = \"sim7.dorsiflexion_deg\"\nvalue = 3.0\n"))
            .err()
            .unwrap();
    assert!(e.to_string().contains("target[0]") && e.to_string().contains("sim7"), "{e}");
    let e = Identification::from_file(write(dir.path(), "")).err().unwrap();
    assert!(e.to_string().contains("at least one"), "{e}");
}

/// Profiles: with one parameter, each point is the objective at x* + t, computed here from the
/// outputs themselves; the covariance is the sd squared; a profile without a posterior is an
/// error naming the field.
#[test]
fn a_profile_of_one_parameter_is_its_objective_and_needs_a_posterior() {
    let names = ["sim2.dorsiflexion_deg"];
    let value = truth(&names)[0] + 0.3;
    let dir = tempfile::tempdir().unwrap();
    // Top-level keys go before the [[parameter]] table that `write` starts with.
    let with = |top: &str, body: &str| {
        let path = write(dir.path(), body);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{top}{text}")).unwrap();
        path
    };
    let body = format!("prior_sigma = 0.5\n[[target]]\noutput = \"{}\"\nvalue = {value}\n", names[0]);
    let id = Identification::from_file(with("profiles = 1\nprofile_points = 4\nprofile_span = 2.0\n", &body)).unwrap();
    let (report, _) = identify(&id).unwrap();
    let shift = report.parameters[0].shift;
    let sd = report.parameters[0].posterior_sd.unwrap();
    let covariance = report.posterior_covariance.as_ref().unwrap();
    assert!((covariance[0][0] - sd * sd).abs() <= 1e-12 * sd * sd, "{covariance:?} vs {sd}");
    let [profile] = report.profiles.as_slice() else { panic!("{:?}", report.profiles) };
    assert_eq!(profile.points.len(), 5, "2 each side and the identified point");
    for p in &profile.points {
        let x = shift + p.t;
        let r0 = (truth_at(&names, x)[0] - value) / value.abs();
        let expected = 0.5 * (r0 * r0 + (x / 0.5).powi(2));
        assert!((p.objective - expected).abs() <= 1e-9 * expected, "t {}: {} vs {expected}", p.t, p.objective);
        assert!((p.laplace - (report.objective_end + 0.5 * (p.t / sd).powi(2))).abs() < 1e-12);
    }
    let e =
        Identification::from_file(with("profiles = 1\n", "[[target]]\noutput = \"frontal_angle.ATF\"\nvalue = 3.0\n"))
            .and_then(|id| identify(&id).map(|_| ()))
            .unwrap_err();
    assert!(e.to_string().contains("profiles"), "{e}");
}

/// A constraint that the truth violates binds: the identified PTT stays at its largest
/// allowed 3D length instead of reaching the shift its targets ask for (0.8 mm), and a range
/// without bounds is an error naming the constraint.
#[test]
fn a_binding_constraint_holds_and_bad_ranges_are_named() {
    let names = ["sim2.dorsiflexion_deg", "sim2.peak_force_dorsi_n.PTT"];
    let values = truth(&names);
    let experiment = Experiment::from_file(root().join("experiments/study_base.toml")).unwrap();
    let ptt = &experiment.atlas.ligaments[experiment.atlas.ligament_index("PTT").unwrap()];
    // PTT.tfs.y moves the TFS end along y: the length at a shift of 0.4 mm, by hand.
    let d = [ptt.tcs[0] - ptt.tfs[0], ptt.tcs[1] - ptt.tfs[1] - 0.4, ptt.tcs[2] - ptt.tfs[2]];
    let at_04 = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let neutral = ptt.neutral_length_3d();
    let (min, max) = if at_04 > neutral { (neutral - 5.0, at_04) } else { (at_04, neutral + 5.0) };
    let dir = tempfile::tempdir().unwrap();
    let mut body: String =
        names.iter().zip(&values).map(|(n, v)| format!("[[target]]\noutput = \"{n}\"\nvalue = {v}\n")).collect();
    body.push_str(&format!("[[constraint]]\noutput = \"length_3d.PTT\"\nmin = {min}\nmax = {max}\nweight = 1e4\n"));
    let id = Identification::from_file(write(dir.path(), &body)).unwrap();
    let (report, _) = identify(&id).unwrap();
    let [c] = report.constraints.as_slice() else { panic!("{:?}", report.constraints) };
    assert!(c.satisfied || (c.identified - at_04).abs() < 1e-4, "{c:?}");
    assert!((c.identified - at_04).abs() < 1e-3, "binds at {at_04}: {c:?}");
    let shift = report.parameters[0].shift;
    assert!((shift - 0.4).abs() < 1e-2, "shift {shift}, not the unconstrained 0.8");
    let e = Identification::from_file(write(
        dir.path(),
        "[[target]]\noutput = \"sim2.dorsiflexion_deg\"\nvalue = 20.0\n[[constraint]]\noutput = \"length_3d.PTT\"\n",
    ))
    .err()
    .unwrap();
    assert!(e.to_string().contains("constraint[0]") && e.to_string().contains("min"), "{e}");
    let e = Identification::from_file(write(
        dir.path(),
        "[[target]]\noutput = \"sim2.dorsiflexion_deg\"\nvalue = 20.0\n[[constraint]]\noutput = \"length_3d.XYZ\"\nmax = 3.0\n",
    ))
    .err()
    .unwrap();
    assert!(e.to_string().contains("constraint[0]") && e.to_string().contains("XYZ"), "{e}");
}

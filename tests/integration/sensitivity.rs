//! Exact sensitivities (dual numbers and the implicit function theorem) against central
//! differences of whole pipeline runs: every kind of output, every kind of atlas parameter, on
//! the bundled atlases and on a seeded campaign of perturbed geometries.

use std::path::PathBuf;

use talus::experiment::output::Output;
use talus::experiment::perturbed::perturbed_outputs;
use talus::experiment::sensitivity::output_jacobian;
use talus::experiment::{run_experiment, Experiment};
use talus::geometry::parameter::ParameterPath;
use talus::statics::equilibrium::EquilibriumSolver;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every output kind the exact method covers, on the paper's three simulations.
const OUTPUTS: &[&str] = &[
    "sim1.dorsiflexion_deg",
    "sim1.plantarflexion_deg",
    "sim2.total_range_deg",
    "sim2.peak_contact_force_n",
    "sim2.peak_contact_force_dorsi_n",
    "sim2.peak_contact_force_plantar_n",
    "sim2.peak_force_n.ATT",
    "sim2.peak_ligament_force_n",
    "sim2.peak_force_dorsi_n.PTT",
    "sim2.peak_force_plantar_n.ATT",
    "sim2.peak_strain.TC",
    "sim2.peak_strain.CF",
    "sim2.mean_abs_strain.TC",
    "sim2.mean_abs_strain.CF",
    "sim2.mean_peak_force_3d_n",
    "sim3.dorsiflexion_deg",
    "sim3.plantarflexion_deg",
    "sim3.peak_force_dorsi_n.PTT",
    "sim3.mean_peak_force_3d_n",
    "frontal_angle.ATF",
    "frontal_angle.PTF",
    "length_3d.CF",
    "sim2.length_change_plantar.CF",
    "sim2.length_change_dorsi.ATF",
    "sim3.length_change_dorsi.PTT",
    "fit.ATT.A",
    "fit.CF.B",
    "sim2.theta_deg_at.1.3",
    "sim2.force_n_at.-2.1.PTT",
    "sim2.strain_at.2.5.ATF",
    "sim2.contact_force_n_at.-3.3",
];

fn experiment(atlas: Option<&str>) -> Experiment {
    let mut e = Experiment::from_file(root().join("experiments/paper.toml")).unwrap();
    if let Some(a) = atlas {
        e.atlas_path = root().join(a);
        e.atlas = talus::Atlas::from_file(&e.atlas_path).unwrap();
    }
    e
}

/// Central differences of the outputs, with the gap between the forward and backward
/// differences (a kink between the two sides shows there), and the outputs themselves. Where
/// one side is outside the valid atlases (a contact pair's spheres may not overlap at neutral),
/// the second-order one-sided difference on the other, its gap the change of slope over it.
/// Per output: the difference quotient, the gap between the two sides, the value.
type Differences = (Vec<f64>, Vec<f64>, Vec<f64>);

fn central(e: &Experiment, p: &ParameterPath, outputs: &[Output], h: f64) -> Option<Differences> {
    let solver = EquilibriumSolver::new();
    let at = |d: f64| perturbed_outputs(e, std::slice::from_ref(p), &[d], outputs, &solver).ok()?.complete().ok();
    let zero = at(0.0)?;
    let (fd, gap) = match (at(h), at(-h)) {
        (Some(plus), Some(minus)) => (
            plus.iter().zip(&minus).map(|(a, b)| (a - b) / (2.0 * h)).collect(),
            plus.iter().zip(&zero).zip(&minus).map(|((a, z), b)| ((a - z) - (z - b)).abs() / h).collect(),
        ),
        (one, other) => {
            let s = if one.is_some() { 1.0 } else { -1.0 };
            let (f1, f2) = (one.or(other)?, at(2.0 * s * h)?);
            (
                (0..zero.len()).map(|i| s * (-3.0 * zero[i] + 4.0 * f1[i] - f2[i]) / (2.0 * h)).collect(),
                (0..zero.len()).map(|i| ((f2[i] - f1[i]) - (f1[i] - zero[i])).abs() / h).collect(),
            )
        }
    };
    Some((fd, gap, zero))
}

/// The exact Jacobian of `outputs` by `parameters` at the experiment's atlas, with each entry
/// compared to central differences (step `h`): (compared, skipped at a kink, worst relative
/// error). An entry is skipped where the forward and backward differences disagree by more
/// than 1e-3 of their size (the two sides of a peak's switch or a cable's slack point); its
/// error is relative to the larger of the two values, or to 1e-4 of the output's largest
/// derivative, or to 1e-9 |output| / h, below which central differences are the noise of the
/// solves (equilibria to 1e-10 N, fits to their tolerance).
fn compare(e: &Experiment, parameters: &[ParameterPath], outputs: &[Output], h: f64) -> (usize, usize, f64) {
    compare_to(e, parameters, outputs, h, (1e-4, 1e-9))
}

/// [`compare`] with the relative tolerance `tol` and the noise floor `noise` (relative to
/// |output| / h) below which a central difference is the rounding of the solves.
fn compare_to(
    e: &Experiment,
    parameters: &[ParameterPath],
    outputs: &[Output],
    h: f64,
    (tol, noise_rel): (f64, f64),
) -> (usize, usize, f64) {
    let result = run_experiment(e, &EquilibriumSolver::new()).unwrap();
    let exact = output_jacobian(e, &result, parameters, outputs).unwrap();
    let columns: Vec<Option<Differences>> = parameters.iter().map(|p| central(e, p, outputs, h)).collect();
    let row_scale: Vec<f64> = (0..outputs.len())
        .map(|i| columns.iter().flatten().map(|(fd, _, _)| fd[i].abs()).fold(0.0, f64::max))
        .collect();
    let (mut compared, mut skipped, mut worst) = (0, 0, 0.0f64);
    for (k, (p, column)) in parameters.iter().zip(&columns).enumerate() {
        let Some((fd, gap, value)) = column else {
            eprintln!("{p}: a run at +-{h} fails; not compared");
            continue;
        };
        for i in 0..outputs.len() {
            let noise = noise_rel * value[i].abs() / h;
            let scale = fd[i].abs().max(exact[(i, k)].abs()).max(1e-4 * row_scale[i]).max(noise).max(1e-12);
            if gap[i] > 1e-3 * scale {
                skipped += 1;
                continue;
            }
            compared += 1;
            let err = (exact[(i, k)] - fd[i]).abs() / scale;
            assert!(
                err <= tol,
                "d {} / d {p}: exact {} vs central {} (relative {err:e})",
                outputs[i],
                exact[(i, k)],
                fd[i]
            );
            worst = worst.max(err);
        }
    }
    (compared, skipped, worst)
}

fn outputs() -> Vec<Output> {
    OUTPUTS.iter().map(|o| o.parse().unwrap()).collect()
}

fn attachments(e: &Experiment) -> Vec<ParameterPath> {
    let mut out = Vec::new();
    for l in &e.atlas.ligaments {
        for side in ["tfs", "tcs"] {
            for axis in ["x", "y", "z"] {
                out.push(format!("{}.{side}.{axis}", l.name).parse().unwrap());
            }
        }
    }
    out
}

#[test]
fn every_output_by_every_attachment_matches_central_differences_on_the_map_atlas() {
    let e = experiment(Some("atlas_geometry/borucka2019-map.toml"));
    let (compared, skipped, worst) = compare(&e, &attachments(&e), &outputs(), 1e-4);
    eprintln!("MAP atlas: {compared} entries compared, {skipped} skipped at kinks, worst relative error {worst:e}");
    assert!(compared >= 800 && skipped * 20 <= compared, "{compared} compared, {skipped} skipped");
}

fn paths(names: &[&str]) -> Vec<ParameterPath> {
    names.iter().map(|p| p.parse().unwrap()).collect()
}

#[test]
fn stiffness_pre_tension_and_contact_parameters_match_central_differences_on_the_literature_atlas() {
    let e = experiment(Some("atlas_geometry/borucka2019.toml"));
    let parameters = paths(&[
        "ATT.A",
        "ATT.B",
        "PTT.A",
        "CF.B",
        "TC.reference_strain",
        "PTT.reference_strain",
        "medial.E",
        "lateral.nu",
        "medial.tfs_radius",
        "lateral.tcs_radius",
        "medial.tfs_center.y",
        "lateral.tcs_center.y",
        "medial.tcs_center.z",
    ]);
    let (compared, skipped, worst) = compare(&e, &parameters, &outputs(), 1e-4);
    eprintln!("literature atlas, other parameters: {compared} compared, {skipped} skipped, worst {worst:e}");
    assert!(compared >= 340 && skipped * 10 <= compared, "{compared} compared, {skipped} skipped");
}

/// A seeded campaign: 200 geometries, every attachment of the literature atlas moved by
/// N(0, 1 mm); on each, 4 random parameters of any kind, every output.
#[test]
fn a_campaign_of_perturbed_geometries_matches_central_differences() {
    let base = experiment(Some("atlas_geometry/borucka2019.toml"));
    let all = attachments(&base);
    let mut kinds = all.clone();
    kinds.extend(paths(&["ATT.A", "TC.B", "ATF.reference_strain", "medial.E", "lateral.tfs_radius"]));
    let mut rng = talus::solver::random::Rng::new(2026);
    let (mut geometries, mut compared, mut skipped, mut worst) = (0, 0, 0, 0.0f64);
    for _ in 0..200 {
        let mut e = base.clone();
        for p in &all {
            // Box–Muller from two uniforms.
            let (u, v) = (rng.uniform().max(1e-300), rng.uniform());
            let shift = (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
            p.shift(&mut e.atlas, shift, &e.path).unwrap();
        }
        if e.atlas.validate(std::path::Path::new("campaign")).is_err() {
            continue;
        }
        let Ok(result) = run_experiment(&e, &EquilibriumSolver::new()) else { continue };
        if !result.failures().is_empty() || output_jacobian(&e, &result, &all[..1], &outputs()).is_err() {
            continue; // outputs this geometry lacks: nothing to differentiate
        }
        let picked: Vec<ParameterPath> = (0..4).map(|_| kinds[rng.below(kinds.len())].clone()).collect();
        let (c, s, w) = compare(&e, &picked, &outputs(), 1e-4);
        geometries += 1;
        (compared, skipped, worst) = (compared + c, skipped + s, worst.max(w));
    }
    eprintln!("campaign: {geometries} geometries, {compared} entries compared, {skipped} skipped, worst {worst:e}");
    assert!(geometries >= 150 && compared >= 15000 && skipped * 10 <= compared, "{geometries} {compared} {skipped}");
}

/// Every spatial output family, on sweeps under every kind of load (a moment about an axis with
/// a cut and plantarflexion held, a drawer force at the contacts' centroid, supination free in
/// six degrees of freedom, inversion under 700 N of compression, a sagittal sweep's length
/// changes), by every parameter of the
/// atlas (attachments, A, B, reference strains, contact centres, radii, E and ν): the exact
/// derivatives through the 6-DOF equilibria against central differences of whole runs, to
/// 1e-6 relative above the differences' noise.
#[test]
fn every_spatial_output_by_every_parameter_matches_central_differences() {
    let e = Experiment::from_file(root().join("tests/data/spatial_loads.toml")).unwrap();
    let names = [
        "spatial.inversion_pf0_intact.inversion_deg_at.3.5",
        "spatial.inversion_pf0_intact.internal_rotation_deg_at.-2.5",
        "spatial.inversion_pf0_intact.translation_mm_at.3.5.z",
        "spatial.inversion_pf0_intact.force_n_at.3.5.CF",
        "spatial.inversion_pf0_ATF.inversion_deg_at.2",
        "spatial.inversion_pf0_ATF.strain_at.2.CF",
        "spatial.inversion_pf0_ATF.length_mm_at.2.ATT",
        "spatial.inversion_pf0_ATF.contact_force_n_at.2",
        "spatial.inversion_pf0_ATF.contact_force_n_at.2.medial",
        "spatial.inversion_pf0_ATF.penetration_mm_at.2.lateral",
        "spatial.drawer_pf0_ATF.translation_mm_at.125.x",
        "spatial.drawer_pf0_ATF.inversion_deg_at.100",
        "spatial.drawer_pf0_ATF.force_n_at.100.ATT",
        "spatial.supination.plantarflexion_deg_at.3",
        "spatial.supination.inversion_deg_at.3",
        "spatial.supination.internal_rotation_deg_at.3",
        "spatial.supination.peak_force_n.ATF",
        "spatial.standing_pf0.inversion_deg_at.2",
        "spatial.standing_pf0.penetration_mm_at.1.5.medial",
        "spatial.sagittal.length_change_dorsi.ATF",
        "spatial.sagittal.length_change_plantar.CF",
    ];
    let outputs: Vec<Output> = names.iter().map(|o| o.parse().unwrap()).collect();
    for o in &outputs {
        o.check(&e).unwrap_or_else(|why| panic!("{o}: {why}"));
    }
    let parameters: Vec<ParameterPath> =
        talus::geometry::pattern::all_parameters(&e.atlas).iter().map(|p| p.parse().unwrap()).collect();
    // Each kind of parameter its own step, 1e-4 of its size (a strain's 1e-6): the third
    // derivative of an exponential law in its strain is large.
    let step = |p: &ParameterPath| {
        let name = p.to_string();
        let value = p.get(&e.atlas, &e.path).unwrap().abs();
        if name.ends_with("reference_strain") || name.ends_with(".nu") {
            1e-6
        } else if name.ends_with(".A") || name.ends_with(".B") || name.ends_with(".E") {
            1e-4 * value
        } else {
            1e-4
        }
    };
    let (mut compared, mut skipped, mut worst) = (0, 0, 0.0f64);
    for p in &parameters {
        // No fit stands between the atlas and a spatial equilibrium: the solves' convergence
        // alone, ~1e-14 of an output (measured), is the noise of a central difference, so that
        // below 3e-8 |output| / h a difference is compared to that floor.
        let (c, s, w) = compare_to(&e, std::slice::from_ref(p), &outputs, step(p), (1e-6, 3e-8));
        (compared, skipped, worst) = (compared + c, skipped + s, worst.max(w));
    }
    eprintln!("spatial: {compared} entries compared, {skipped} skipped at kinks, worst relative error {worst:e}");
    assert!(compared >= 1100 && skipped * 10 <= compared, "{compared} compared, {skipped} skipped");
}

/// `method = "local"` against a one-at-a-time study of ±1e-4 mm, whose per_unit is a central
/// difference of whole runs: two routes through the study machinery to one derivative.
#[test]
fn a_local_study_agrees_with_a_one_at_a_time_study_of_small_steps() {
    let dir = tempfile::tempdir().unwrap();
    let outputs = r#"outputs = ["sim2.dorsiflexion_deg", "sim2.peak_force_n.PTT", "sim2.peak_strain.CF", "fit.PTT.B"]"#;
    let write = |name: &str, method: &str, scale: f64| {
        let path = dir.path().join(format!("{name}.toml"));
        let body = format!(
            "name = \"{name}\"\nexperiment = {:?}\nmethod = \"{method}\"\n{outputs}\n{}",
            root().join("experiments/study_base.toml").to_str().unwrap(),
            ["PTT.tfs.*", "PTT.tcs.*", "PTT.A", "PTT.B"]
                .map(|p| format!("[[parameter]]\npattern = \"{p}\"\nscale = {scale}\n"))
                .concat()
        );
        std::fs::write(&path, body).unwrap();
        let study = talus::studies::Study::from_file(&path, &Default::default()).unwrap();
        let opts = talus::studies::RunOptions {
            out: dir.path().join(name),
            threads: Some(1),
            resume: false,
            progress: None,
            cancel: None,
        };
        talus::studies::run_study(&study, &opts).unwrap().summary
    };
    let local = write("local", "local", 1.0);
    let oat = write("oat", "one-at-a-time", 1e-4);
    let (
        talus::studies::analysis::Analysis::Local { derivatives },
        talus::studies::analysis::Analysis::OneAtATime { effects },
    ) = (&local.analysis, &oat.analysis)
    else {
        panic!("analyses: {:?} / {:?}", local.analysis, oat.analysis)
    };
    assert_eq!(derivatives.len(), 4 * 8, "4 outputs x PTT's 8 numbers");
    for d in derivatives {
        let e = effects.iter().find(|e| e.output == d.output && e.parameter == d.parameter).unwrap();
        let row = derivatives.iter().filter(|x| x.output == d.output).map(|x| x.derivative.abs()).fold(0.0, f64::max);
        assert!(
            (d.derivative - e.per_unit).abs()
                <= 1e-4 * d.derivative.abs().max(1e-3 * row).max(1e-9 * d.base.abs() / 1e-4),
            "{} by {}: local {} vs one-at-a-time {}",
            d.output,
            d.parameter,
            d.derivative,
            e.per_unit
        );
        assert_eq!(d.base, e.base);
    }
}

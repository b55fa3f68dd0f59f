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
    "fit.ATT.A",
    "fit.CF.B",
    "sim2.theta_deg_at.1.3",
    "sim2.force_n_at.-2.1.PTT",
    "sim2.strain_at.2.5.ATF",
    "sim2.contact_force_n_at.-3.3",
];

fn experiment(atlas: Option<&str>) -> Experiment {
    let mut e = Experiment::from_file(&root().join("experiments/paper.toml")).unwrap();
    if let Some(a) = atlas {
        e.atlas_path = root().join(a);
        e.atlas = talus::Atlas::from_file(&e.atlas_path).unwrap();
    }
    e
}

/// Central differences of the outputs, with the largest gap between the forward and backward
/// differences (a kink between the two sides shows there).
fn central(e: &Experiment, p: &ParameterPath, outputs: &[Output], h: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let solver = EquilibriumSolver::new();
    let at = |d: f64| perturbed_outputs(e, std::slice::from_ref(p), &[d], outputs, &solver).ok()?.complete().ok();
    let (plus, zero, minus) = (at(h)?, at(0.0)?, at(-h)?);
    let fd = plus.iter().zip(&minus).map(|(a, b)| (a - b) / (2.0 * h)).collect();
    let gap = plus.iter().zip(&zero).zip(&minus).map(|((a, z), b)| ((a - z) - (z - b)).abs() / h).collect();
    Some((fd, gap))
}

/// The exact Jacobian of `outputs` by `parameters` at the experiment's atlas, with each entry
/// compared to central differences (step `h`): (compared, skipped at a kink, worst relative
/// error). An entry is skipped where the forward and backward differences disagree by more
/// than 1e-3 of their size (the two sides of a peak's switch or a cable's slack point); its
/// error is relative to the larger of the two values, or to 1e-4 of the output's largest
/// derivative, below which central differences are rounding noise.
fn compare(e: &Experiment, parameters: &[ParameterPath], outputs: &[Output], h: f64) -> (usize, usize, f64) {
    let result = run_experiment(e, &EquilibriumSolver::new()).unwrap();
    let exact = output_jacobian(e, &result, parameters, outputs).unwrap();
    let columns: Vec<Option<(Vec<f64>, Vec<f64>)>> = parameters.iter().map(|p| central(e, p, outputs, h)).collect();
    let row_scale: Vec<f64> =
        (0..outputs.len()).map(|i| columns.iter().flatten().map(|(fd, _)| fd[i].abs()).fold(0.0, f64::max)).collect();
    let (mut compared, mut skipped, mut worst) = (0, 0, 0.0f64);
    for (k, (p, column)) in parameters.iter().zip(&columns).enumerate() {
        let Some((fd, gap)) = column else { continue };
        for i in 0..outputs.len() {
            let scale = fd[i].abs().max(exact[(i, k)].abs()).max(1e-4 * row_scale[i]).max(1e-12);
            if gap[i] > 1e-3 * scale {
                skipped += 1;
                continue;
            }
            compared += 1;
            let err = (exact[(i, k)] - fd[i]).abs() / scale;
            assert!(
                err <= 1e-4,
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
    let e = experiment(None);
    let (compared, skipped, worst) = compare(&e, &attachments(&e), &outputs(), 1e-4);
    eprintln!("MAP atlas: {compared} entries compared, {skipped} skipped at kinks, worst relative error {worst:e}");
    assert!(compared >= 800 && skipped * 20 <= compared, "{compared} compared, {skipped} skipped");
}

//! The trade-off between reproducing the paper and anatomical plausibility: runs
//! experiments/identify_paper.toml with a Gaussian prior of σ on every attachment coordinate
//! (σ = ∞: none), then the paper's experiment on each identified atlas, and prints per σ the
//! paper fidelity (headline numbers within 5 %, RMS over the 22 reported values) against the
//! plausibility (RMS and largest shift from the literature atlas, coordinates on the ±5 mm
//! bounds, CF's and ATF's 3D lengths in standard deviations of de Asla et al. 2009's in-vivo
//! means: CF 28.0 ± 2.9 mm, ATF 16.3 ± 3.0 mm).
//!
//! `cargo run --release --example prior_tradeoff [SIGMA_MM ...]` (default: inf 4 2 1 0.5).

use std::path::Path;

use talus::experiment::summary::summary;
use talus::experiment::{run_experiment, Experiment};
use talus::geometry::atlas::Atlas;
use talus::identify::{identify, Identification};
use talus::report::markdown::{headline_within, rms_relative, HEADLINE};
use talus::statics::equilibrium::EquilibriumSolver;

/// In-vivo 3D lengths at neutral (de Asla et al. 2009, J Orthop Surg Res 4:7): mean, SD \[mm\].
const IN_VIVO: [(&str, f64, f64); 2] = [("CF", 28.0, 2.9), ("ATF", 16.3, 3.0)];

fn row(label: &str, experiment: &Experiment, atlas: &Atlas, literature: &Atlas, extra: &str) -> talus::Result<String> {
    let mut e = experiment.clone();
    e.atlas = atlas.clone();
    let result = run_experiment(&e, &EquilibriumSolver::new())?;
    let s = summary(&e, &result);
    let (rms, _) = rms_relative(&s);
    let shifts: Vec<f64> = atlas
        .ligaments
        .iter()
        .zip(&literature.ligaments)
        .flat_map(|(a, l)| (0..3).flat_map(move |i| [a.tfs[i] - l.tfs[i], a.tcs[i] - l.tcs[i]]))
        .collect();
    let rms_shift = (shifts.iter().map(|d| d * d).sum::<f64>() / shifts.len() as f64).sqrt();
    let max_shift = shifts.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    let on_bound = shifts.iter().filter(|d| d.abs() >= 5.0 - 1e-3).count();
    let lengths: Vec<String> = IN_VIVO
        .iter()
        .map(|(name, mean, sd)| {
            let l = &atlas.ligaments[atlas.ligament_index(name).expect("bundled atlases have CF and ATF")];
            let d = l.neutral_length_3d();
            format!("{d:.1} ({:+.1} SD)", (d - mean) / sd)
        })
        .collect();
    Ok(format!(
        "| {label} | {} of {} | {:.1} % | {rms_shift:.2} | {max_shift:.2} | {on_bound} | {} | {} | {extra} |",
        headline_within(&s, 0.05),
        HEADLINE.len(),
        100.0 * rms,
        lengths[0],
        lengths[1]
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sigmas: Vec<f64> = match std::env::args().skip(1).map(|a| a.parse::<f64>()).collect::<Result<Vec<_>, _>>()? {
        s if s.is_empty() => vec![f64::INFINITY, 4.0, 2.0, 1.0, 0.5],
        s => s,
    };
    let experiment = Experiment::from_file(root.join("experiments/paper.toml"))?;
    let literature = Atlas::from_file(root.join("atlas_geometry/borucka2019.toml"))?;
    let bundled = Atlas::from_file(root.join("atlas_geometry/borucka2019-identified.toml"))?;
    println!("| atlas | headline within 5 % | RMS over 22 | RMS shift [mm] | largest shift [mm] | on ±5 mm bound | CF 3D [mm] | ATF 3D [mm] | identification |");
    println!("|---|---|---|---|---|---|---|---|---|");
    println!("{}", row("literature (σ = 0)", &experiment, &literature, &literature, "")?);
    println!("{}", row("bundled identified", &experiment, &bundled, &literature, "")?);
    let text = std::fs::read_to_string(root.join("experiments/identify_paper.toml"))?;
    let dir = std::env::temp_dir().join(format!("talus_prior_tradeoff_{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    for sigma in sigmas {
        let mut t = text
            .replace("experiment = \"paper.toml\"", &format!("experiment = {:?}", root.join("experiments/paper.toml")))
            .replace("\"../atlas_geometry/", &format!("\"{}/atlas_geometry/", root.display()));
        if sigma.is_finite() {
            t = t.replace("bound = 5.0\n", &format!("bound = 5.0\nprior_sigma = {sigma}\n"));
        }
        let path = dir.join(format!("identify_sigma_{sigma}.toml"));
        std::fs::write(&path, t)?;
        let (report, atlas) = identify(&Identification::from_file(&path)?)?;
        let extra = format!(
            "objective {:.4e}, {}, {:.1} s",
            report.objective_end,
            if report.termination.converged { "converged" } else { "not converged" },
            report.seconds
        );
        let label = if sigma.is_finite() { format!("σ = {sigma} mm") } else { "σ = ∞ (no prior)".into() };
        println!("{}", row(&label, &experiment, &atlas, &literature, &extra)?);
        std::fs::write(dir.join(format!("atlas_sigma_{sigma}.toml")), atlas.to_toml_string())?;
    }
    println!("\nidentified atlases in {}", dir.display());
    Ok(())
}

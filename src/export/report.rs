//! report.md: every number Section 3 of the paper reports beside talus's value and the
//! relative difference, with the figures.

use std::fmt::Write as _;
use std::path::Path;

use super::write_atomic;
use crate::error::Result;
use crate::experiment::summary::{SimulationSummary, Summary};
use crate::statics::sweep::Control;

/// A figure written, and what it shows.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct FigureFile {
    /// File stem under `figures/` (both .svg and .png exist).
    pub stem: String,
    /// The paper figure it stands for, if any.
    pub paper: String,
    /// What it shows, in a sentence.
    pub caption: String,
}

/// What a paper number measures, read off a simulation summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Quantity {
    /// Dorsiflexion range at the most negative load \[deg\].
    Dorsiflexion,
    /// Plantarflexion range at the most positive load \[deg\].
    Plantarflexion,
    /// Their sum \[deg\].
    TotalRange,
    /// A ligament's peak strain [%].
    PeakStrain(&'static str),
    /// A ligament's mean abs. strain [%].
    MeanAbsStrain(&'static str),
    /// A ligament's peak force in dorsiflexion \[N\].
    PeakForceDorsi(&'static str),
    /// A ligament's peak force in plantarflexion \[N\].
    PeakForcePlantar(&'static str),
    /// The larger of two ligaments' peak forces \[N\] (the paper gives a bound).
    PeakForceOf(&'static str, &'static str),
    /// Every ligament's peak force \[N\] (the paper gives a bound).
    PeakLigamentForce,
    /// Peak contact force \[N\].
    PeakContact,
    /// Peak contact force in plantarflexion \[N\].
    PeakContactPlantar,
    /// Mean peak 3D force under the calibration displacements \[N\].
    MeanPeak3d,
}

/// One number of the paper's Section 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperNumber {
    /// The simulation it belongs to, as named in experiments/paper.toml.
    pub simulation: &'static str,
    pub quantity: Quantity,
    pub value: f64,
    /// `=` for a reported value, `<` for a bound ("under 17.00 N").
    pub relation: char,
    pub text: &'static str,
}

const fn n(simulation: &'static str, quantity: Quantity, value: f64, text: &'static str) -> PaperNumber {
    PaperNumber { simulation, quantity, value, relation: '=', text }
}

const fn below(simulation: &'static str, quantity: Quantity, value: f64, text: &'static str) -> PaperNumber {
    PaperNumber { simulation, quantity, value, relation: '<', text }
}

/// Section 3 of Borucka & Ciszkiewicz 2019, number by number.
pub const SECTION3: [PaperNumber; 24] = [
    n("sim1", Quantity::Dorsiflexion, 10.79, "#1 dorsiflexion range [deg]"),
    n("sim1", Quantity::Plantarflexion, 19.86, "#1 plantarflexion range [deg]"),
    n("sim1", Quantity::TotalRange, 30.65, "#1 total range [deg]"),
    n("sim1", Quantity::PeakStrain("TC"), 2.09, "#1 TC peak strain [%]"),
    n("sim1", Quantity::PeakStrain("CF"), 3.38, "#1 CF peak strain [%]"),
    n("sim1", Quantity::MeanAbsStrain("TC"), 2.08, "#1 TC mean abs. strain [%]"),
    n("sim1", Quantity::MeanAbsStrain("CF"), 2.22, "#1 CF mean abs. strain [%]"),
    below("sim1", Quantity::PeakForceOf("ATT", "PTT"), 17.00, "#1 ATT and PTT peak forces [N]"),
    n("sim1", Quantity::PeakContact, 16.91, "#1 peak contact force [N]"),
    n("sim2", Quantity::Dorsiflexion, 23.54, "#2 dorsiflexion range [deg]"),
    n("sim2", Quantity::Plantarflexion, 35.70, "#2 plantarflexion range [deg]"),
    n("sim2", Quantity::TotalRange, 59.24, "#2 total range [deg]"),
    n("sim2", Quantity::PeakStrain("TC"), 4.25, "#2 TC peak strain [%]"),
    n("sim2", Quantity::PeakStrain("CF"), 3.89, "#2 CF peak strain [%]"),
    n("sim2", Quantity::MeanAbsStrain("TC"), 1.38, "#2 TC mean abs. strain [%]"),
    n("sim2", Quantity::MeanAbsStrain("CF"), 2.83, "#2 CF mean abs. strain [%]"),
    below("sim2", Quantity::PeakLigamentForce, 375.00, "#2 every ligament's peak force [N]"),
    n("sim2", Quantity::PeakForceDorsi("PTT"), 370.93, "#2 PTT peak force, dorsiflexion [N]"),
    n("sim2", Quantity::PeakForcePlantar("ATT"), 239.78, "#2 ATT peak force, plantarflexion [N]"),
    n("sim2", Quantity::PeakContact, 372.62, "#2 peak contact force [N]"),
    n("sim3", Quantity::Dorsiflexion, 24.94, "#3 dorsiflexion range [deg]"),
    n("sim3", Quantity::Plantarflexion, 32.03, "#3 plantarflexion range [deg]"),
    n("sim3", Quantity::TotalRange, 56.97, "#3 total range [deg]"),
    n("sim2", Quantity::MeanPeak3d, 374.92, "3D mean peak force under the ±4 mm displacements [N]"),
];

/// The paper's "decrease close to 100 N" of the plantarflexion contact force from #2 to #3 \[N\].
pub const SIM3_CONTACT_DROP_N: f64 = 100.0;

/// talus's value of a quantity in a simulation summary.
pub fn value_of(q: Quantity, s: &SimulationSummary) -> Option<f64> {
    let lig = |name: &str| s.ligaments.iter().find(|l| l.name == name);
    match q {
        Quantity::Dorsiflexion => s.dorsiflexion_deg,
        Quantity::Plantarflexion => s.plantarflexion_deg,
        Quantity::TotalRange => s.total_range_deg,
        Quantity::PeakStrain(l) => lig(l).map(|l| 100.0 * l.peak_strain),
        Quantity::MeanAbsStrain(l) => lig(l).map(|l| 100.0 * l.mean_abs_strain),
        Quantity::PeakForceDorsi(l) => lig(l).map(|l| l.peak_force_dorsi_n),
        Quantity::PeakForcePlantar(l) => lig(l).map(|l| l.peak_force_plantar_n),
        Quantity::PeakForceOf(a, b) => Some(lig(a)?.peak_force_n.max(lig(b)?.peak_force_n)),
        Quantity::PeakLigamentForce => s.ligaments.iter().map(|l| l.peak_force_n).reduce(f64::max),
        Quantity::PeakContact => Some(s.peak_contact_force_n),
        Quantity::PeakContactPlantar => Some(s.peak_contact_force_plantar_n),
        Quantity::MeanPeak3d => Some(s.mean_peak_force_3d_n),
    }
}

/// RMS of the relative differences to the paper's reported values (bounds left out), and how
/// many values it covers.
pub fn rms_relative(summary: &Summary) -> (f64, usize) {
    let sim = |name: &str| summary.simulations.iter().find(|s| s.name == name);
    let d: Vec<f64> = SECTION3
        .iter()
        .filter(|p| p.relation == '=')
        .filter_map(|p| sim(p.simulation).and_then(|s| value_of(p.quantity, s)).map(|v| v / p.value - 1.0))
        .collect();
    ((d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt(), d.len())
}

/// Writes report.md in `dir` for a summary and its figures.
pub fn write_report(dir: &Path, summary: &Summary, figures: &[FigureFile]) -> Result<()> {
    let mut md = String::new();
    let _ = writeln!(md, "# talus and Borucka & Ciszkiewicz (2019), side by side\n");
    let _ = writeln!(
        md,
        "Experiment `{}`, law `{}`, atlas `{}`, talus {}. Written by `talus run` (or `talus plot`); \
         every talus number below comes from `summary.json` in this folder.\n",
        summary.experiment, summary.law, summary.atlas, summary.talus_version
    );
    let _ = writeln!(md, "## Section 3, number by number\n");
    let _ = writeln!(md, "| quantity | paper | talus | relative difference |\n|---|---:|---:|---:|");
    let sim = |name: &str| summary.simulations.iter().find(|s| s.name == name);
    for p in &SECTION3 {
        let talus = sim(p.simulation).and_then(|s| value_of(p.quantity, s));
        let (paper, diff) = match (p.relation, talus) {
            ('<', Some(v)) => (
                format!("< {:.2}", p.value),
                if v < p.value {
                    "holds".to_string()
                } else {
                    format!("exceeds by {:.1} %", 100.0 * (v / p.value - 1.0))
                },
            ),
            ('<', None) => (format!("< {:.2}", p.value), "—".into()),
            (_, Some(v)) => (format!("{:.2}", p.value), format!("{:+.1} %", 100.0 * (v / p.value - 1.0))),
            (_, None) => (format!("{:.2}", p.value), "—".into()),
        };
        let _ =
            writeln!(md, "| {} | {} | {} | {} |", p.text, paper, talus.map_or("—".into(), |v| format!("{v:.2}")), diff);
    }
    if let (Some(s2), Some(s3)) = (sim("sim2"), sim("sim3")) {
        let drop = s2.peak_contact_force_plantar_n - s3.peak_contact_force_plantar_n;
        let _ = writeln!(
            md,
            "| #3 drop of the plantarflexion contact force from #2 [N] | ≈ {:.0} | {:.2} | {:+.1} % |",
            SIM3_CONTACT_DROP_N,
            drop,
            100.0 * (drop / SIM3_CONTACT_DROP_N - 1.0)
        );
    }
    let (rms, count) = rms_relative(summary);
    let _ = writeln!(md, "\nRMS of the relative differences over the {count} reported values: {:.1} %.", 100.0 * rms);
    let _ = writeln!(
        md,
        "\nThe paper's geometry is unpublished; the bundled atlas is an estimate (see its `source` fields), so \
         differences are expected until the atlas is identified from these numbers.\n"
    );
    let _ = writeln!(md, "## Simulations\n");
    let _ = writeln!(md, "| simulation | prescribed | accepted | dorsiflexion [deg] | plantarflexion [deg] | peak contact [N] | calibration |\n|---|---|---:|---:|---:|---:|---|");
    for s in &summary.simulations {
        let o = |v: Option<f64>| v.map_or("failed".into(), |v| format!("{v:.2}"));
        let _ = writeln!(
            md,
            "| {} | {} … {} {} ({} steps) | {}/{} | {} | {} | {:.2} | {} |",
            s.name,
            s.prescribed_range().1,
            s.prescribed_range().2,
            if s.control == Control::Angle { "deg" } else { "N·m" },
            s.steps,
            s.accepted_steps,
            s.steps,
            o(s.dorsiflexion_deg),
            o(s.plantarflexion_deg),
            s.peak_contact_force_n,
            s.calibration
        );
    }
    let notes = super::text::statics_notes(summary);
    if !notes.is_empty() {
        let _ = writeln!(md, "\n### Stability and failed steps\n");
        for line in notes.lines() {
            let _ = writeln!(md, "- {line}");
        }
    }
    let _ = writeln!(md, "\n## Figures\n");
    for f in figures {
        let paper = if f.paper.is_empty() { String::new() } else { format!("{} analogue: ", f.paper) };
        let _ = writeln!(md, "### {}{}\n\n{}\n\n![{}](figures/{}.png)\n", paper, f.stem, f.caption, f.stem, f.stem);
    }
    write_atomic(&dir.join("report.md"), md.as_bytes())
}

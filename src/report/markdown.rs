//! report.md: every number Section 3 of the paper reports beside talus's value and the
//! relative difference, with the figures.

use std::fmt::Write as _;
use std::path::Path;

use crate::calibration::fitted::FittedModel;
use crate::error::Result;
use crate::experiment::output::Output;
use crate::experiment::summary::{SimulationSummary, Summary};
use crate::io::write_atomic;
use crate::statics::sweep::Control;
use crate::targets::Targets;

/// A figure written, and what it shows.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize, schemars::JsonSchema)]
pub struct FigureFile {
    /// File stem under `figures/` (both .svg and .png exist).
    pub stem: String,
    /// The paper figure it stands for, if any.
    pub paper: String,
    /// What it shows, in a sentence.
    pub caption: String,
}

/// One number of the paper's Section 3.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PaperNumber {
    /// What it measures, as a named output (its simulation named as in experiments/paper.toml).
    pub output: Output,
    /// The paper's value, in percent for strains (the output times 100), else in its unit.
    pub value: f64,
    /// `=` for a reported value, `<` for a bound ("under 17.00 N").
    pub relation: char,
    /// The row's label.
    pub text: &'static str,
}

impl PaperNumber {
    /// talus's value in the paper's unit, read off the simulation summaries.
    pub fn talus(&self, simulations: &[SimulationSummary]) -> Option<f64> {
        let percent = self.output.is_strain();
        self.output.summary_value(simulations).map(|v| if percent { 100.0 * v } else { v })
    }
}

/// Section 3 of Borucka & Ciszkiewicz 2019, number by number.
fn section3() -> Vec<PaperNumber> {
    let row = |output: &str, relation: char, value: f64, text: &'static str| PaperNumber {
        output: output.parse().expect("the rows below name valid outputs"),
        value,
        relation,
        text,
    };
    vec![
        row("sim1.dorsiflexion_deg", '=', 10.79, "#1 dorsiflexion range [deg]"),
        row("sim1.plantarflexion_deg", '=', 19.86, "#1 plantarflexion range [deg]"),
        row("sim1.total_range_deg", '=', 30.65, "#1 total range [deg]"),
        row("sim1.peak_strain.TC", '=', 2.09, "#1 TC peak strain [%]"),
        row("sim1.peak_strain.CF", '=', 3.38, "#1 CF peak strain [%]"),
        row("sim1.mean_abs_strain.TC", '=', 2.08, "#1 TC mean abs. strain [%]"),
        row("sim1.mean_abs_strain.CF", '=', 2.22, "#1 CF mean abs. strain [%]"),
        row("sim1.peak_force_n.ATT", '<', 17.00, "#1 ATT peak force [N]"),
        row("sim1.peak_force_n.PTT", '<', 17.00, "#1 PTT peak force [N]"),
        row("sim1.peak_contact_force_n", '=', 16.91, "#1 peak contact force [N]"),
        row("sim2.dorsiflexion_deg", '=', 23.54, "#2 dorsiflexion range [deg]"),
        row("sim2.plantarflexion_deg", '=', 35.70, "#2 plantarflexion range [deg]"),
        row("sim2.total_range_deg", '=', 59.24, "#2 total range [deg]"),
        row("sim2.peak_strain.TC", '=', 4.25, "#2 TC peak strain [%]"),
        row("sim2.peak_strain.CF", '=', 3.89, "#2 CF peak strain [%]"),
        row("sim2.mean_abs_strain.TC", '=', 1.38, "#2 TC mean abs. strain [%]"),
        row("sim2.mean_abs_strain.CF", '=', 2.83, "#2 CF mean abs. strain [%]"),
        row("sim2.peak_ligament_force_n", '<', 375.00, "#2 every ligament's peak force [N]"),
        row("sim2.peak_force_dorsi_n.PTT", '=', 370.93, "#2 PTT peak force, dorsiflexion [N]"),
        row("sim2.peak_force_plantar_n.ATT", '=', 239.78, "#2 ATT peak force, plantarflexion [N]"),
        row("sim2.peak_contact_force_n", '=', 372.62, "#2 peak contact force [N]"),
        row("sim3.dorsiflexion_deg", '=', 24.94, "#3 dorsiflexion range [deg]"),
        row("sim3.plantarflexion_deg", '=', 32.03, "#3 plantarflexion range [deg]"),
        row("sim3.total_range_deg", '=', 56.97, "#3 total range [deg]"),
        row("sim2.mean_peak_force_3d_n", '=', 374.92, "3D mean peak force under the ±4 mm displacements [N]"),
    ]
}

/// The paper's "decrease close to 100 N" of the plantarflexion contact force from #2 to #3 \[N\].
pub const SIM3_CONTACT_DROP_N: f64 = 100.0;

/// Why a ligament whose sagittal projection is short reaches planar strains near 1 while its 3D
/// strain stays small (the paper's Fig. 2: ATF and PTF run mostly along z): a paragraph per
/// ligament whose planar slack length is under half its 3D one, with the numbers of this run.
fn short_projections(md: &mut String, fitted: &FittedModel) {
    let targets = Targets::compute(fitted.atlas(), fitted.law(), &fitted.settings().displacements_mm);
    let mut lines = Vec::new();
    for ((spec, t), fit) in fitted.atlas().ligaments.iter().zip(&targets.ligaments).zip(fitted.fits()) {
        let (l2, l3) = (spec.slack_length_2d(), spec.slack_length_3d());
        if l2 >= 0.5 * l3 {
            continue;
        }
        let peak = |f: fn(&crate::targets::TargetPoint) -> f64| t.points.iter().map(f).fold(0.0, f64::max);
        lines.push(format!(
            "- {}: {:.2} mm on the plane of {:.2} mm in 3D; under the ±{:.0} mm displacements its planar strain reaches {:.3} while its 3D strain reaches {:.3}; planar B {:.3} against the 3D B {:.3}.",
            spec.name,
            l2,
            l3,
            fitted.settings().displacements_mm.iter().flatten().fold(0.0, |m: f64, v| m.max(v.abs())),
            peak(|p| p.strain_2d),
            peak(|p| p.strain_3d),
            fit.b,
            spec.b
        ));
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "Ligaments that run mostly out of the sagittal plane have short projections: a displacement in the plane \
         changes their planar length by a large fraction of it, and little of their 3D length. Their planar \
         strains are therefore large (near 1 and beyond) where the 3D ones are small, and the fitted planar law \
         takes a B far below the 3D one to give the same forces at them.\n"
    );
    for l in lines {
        let _ = writeln!(md, "{l}");
    }
    let _ = writeln!(md);
}

/// RMS of the relative differences to the paper's reported values (bounds left out), and how
/// many values it covers.
pub fn rms_relative(summary: &Summary) -> (f64, usize) {
    let d: Vec<f64> = section3()
        .iter()
        .filter(|p| p.relation == '=')
        .filter_map(|p| p.talus(&summary.simulations).map(|v| v / p.value - 1.0))
        .collect();
    ((d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt(), d.len())
}

/// The paper's 12 headline numbers, as outputs: the dorsiflexion and plantarflexion ranges of
/// #1–#3, and of #2 PTT's and ATT's peak forces, the peak contact force, TC's and CF's peak
/// strains, and the 3D mean peak force.
pub const HEADLINE: [&str; 12] = [
    "sim1.dorsiflexion_deg",
    "sim1.plantarflexion_deg",
    "sim2.dorsiflexion_deg",
    "sim2.plantarflexion_deg",
    "sim3.dorsiflexion_deg",
    "sim3.plantarflexion_deg",
    "sim2.peak_force_dorsi_n.PTT",
    "sim2.peak_force_plantar_n.ATT",
    "sim2.peak_contact_force_n",
    "sim2.peak_strain.TC",
    "sim2.peak_strain.CF",
    "sim2.mean_peak_force_3d_n",
];

/// How many of the [`HEADLINE`] numbers a summary reproduces within `tolerance` (relative).
pub fn headline_within(summary: &Summary, tolerance: f64) -> usize {
    section3()
        .iter()
        .filter(|p| HEADLINE.contains(&p.output.to_string().as_str()))
        .filter(|p| p.talus(&summary.simulations).is_some_and(|v| (v / p.value - 1.0).abs() <= tolerance))
        .count()
}

/// Whether a summary is the paper's experiment: simulations named sim1, sim2 and sim3 under
/// moment control, from −0.2 to 0.2 N·m, −5 to 5 and −5 to 5 in 51 steps each, sim1 and sim2
/// on the experiment's own atlas and sim3 on a modified one (calibrated anew). Err says what
/// differs.
fn paper_experiment(summary: &Summary) -> std::result::Result<(), String> {
    for (name, half, modified) in [("sim1", 0.2, false), ("sim2", 5.0, false), ("sim3", 5.0, true)] {
        let Some(s) = summary.simulations.iter().find(|s| s.name == name) else {
            return Err(format!("it has no simulation `{name}`"));
        };
        let range = s.prescribed_range();
        if range != (Control::Moment, -half, half) || s.steps != 51 {
            return Err(format!(
                "its `{name}` prescribes {} {} .. {} in {} steps, where the paper's runs −{half} .. {half} N·m in 51",
                if range.0 == Control::Angle { "angles" } else { "moments" },
                range.1,
                range.2,
                s.steps
            ));
        }
        if (s.calibration != "base") != modified {
            return Err(format!(
                "its `{name}` {} the atlas, where the paper's {}",
                if modified { "does not modify" } else { "modifies" },
                if modified { "moves PTT's TFS attachment" } else { "does not" }
            ));
        }
    }
    Ok(())
}

/// The paper's Section 3 table, row by row, with a footnote for each row that is no number.
fn paper_table(md: &mut String, summary: &Summary) {
    let _ = writeln!(md, "## Section 3, number by number\n");
    let _ = writeln!(md, "| quantity | paper | talus | relative difference |\n|---|---:|---:|---:|");
    let sim = |name: &str| summary.simulations.iter().find(|s| s.name == name);
    let mut missing = false;
    for p in &section3() {
        let talus = p.talus(&summary.simulations);
        missing |= talus.is_none();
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
        let value = talus.map_or("— (b)".into(), |v| format!("{v:.2}"));
        let _ = writeln!(md, "| {} | {} | {} | {} |", p.text, paper, value, diff);
    }
    let mut footnotes = Vec::new();
    if let (Some(s2), Some(s3)) = (sim("sim2"), sim("sim3")) {
        let drop = s2.peak_contact_force_plantar_n - s3.peak_contact_force_plantar_n;
        if drop.abs() <= 1e-9 * s2.peak_contact_force_plantar_n.abs().max(1.0) {
            let _ = writeln!(
                md,
                "| #3 drop of the plantarflexion contact force from #2 [N] (a) | ≈ {SIM3_CONTACT_DROP_N:.0} | none | — |"
            );
            let ptt = s3.ligaments.iter().find(|l| l.name == "PTT").map(|l| l.peak_force_plantar_n);
            footnotes.push(match ptt {
                Some(0.0) => "(a) In #3, PTT is slack at every plantarflexion load, so moving its TFS attachment \
                    changes nothing there: #3's plantarflexion equilibria are #2's, and the contact force cannot drop. \
                    No nearby reading of the change engages PTT there (`tests/integration/sim3.rs` tries the shift in the TFS or \
                    the TCS, ±1 mm, the slack length recomputed or kept, (A, B) refitted or kept; \
                    `cargo run --release --example sim3_readings` prints what each gives)."
                    .to_string(),
                _ => format!(
                    "(a) #3's plantarflexion peak contact force equals #2's ({:.2} N): the change of #3 leaves it as it is.",
                    s2.peak_contact_force_plantar_n
                ),
            });
        } else {
            let _ = writeln!(
                md,
                "| #3 drop of the plantarflexion contact force from #2 [N] | ≈ {:.0} | {:.2} | {:+.1} % |",
                SIM3_CONTACT_DROP_N,
                drop,
                100.0 * (drop / SIM3_CONTACT_DROP_N - 1.0)
            );
        }
    }
    if missing {
        footnotes.push(
            "(b) talus has no value: the step at that extreme load was not accepted (see Simulations), so the range \
             or peak it bounds is not reported."
                .to_string(),
        );
    }
    for f in &footnotes {
        let _ = writeln!(md, "\n{f}");
    }
    let (rms, count) = rms_relative(summary);
    let _ = writeln!(
        md,
        "\nRMS of the relative differences over the {count} reported values: {:.1} %. Headline numbers (ranges of #1–#3; \
         #2's PTT and ATT peak forces, peak contact force, TC and CF peak strains; the 3D mean peak force) within 5 %: {} of {}.",
        100.0 * rms,
        headline_within(summary, 0.05),
        HEADLINE.len()
    );
}

/// The atlas's anatomy against the priors: neutral lengths and length changes as z-scores, the
/// in-vivo signs, the cartilage's compression.
fn plausibility_table(md: &mut String, p: &crate::experiment::plausibility::Plausibility) {
    let _ = writeln!(
        md,
        "## Anatomical plausibility
"
    );
    let _ = writeln!(
        md,
        "Against the priors `{}` (data/anatomy_priors.toml, each with its source).\n\n\
         | ligament | 3D length at neutral [mm] | published mean ± SD [mm] | z |\n|---|---:|---:|---:|",
        p.priors
    );
    for l in &p.lengths {
        let _ =
            writeln!(md, "| {} | {:.2} | {:.2} ± {:.2} | {:+.2} |", l.ligament, l.length_mm, l.mean_mm, l.sd_mm, l.z);
    }
    if let Some(sim) = &p.simulation {
        let _ = writeln!(
            md,
            "\n| ligament | to the end of {sim} | change | in vivo (de Asla et al. 2009) | z | sign as in vivo |\n|---|---|---:|---:|---:|---|"
        );
        for c in &p.changes {
            let pct = |v: f64| format!("{:+.1} %", 100.0 * v);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} ± {:.1} % | {} | {} |",
                c.ligament,
                if c.end == crate::geometry::priors::End::Plantar { "plantarflexion" } else { "dorsiflexion" },
                c.change.map_or("—".into(), pct),
                pct(c.mean),
                100.0 * c.sd,
                c.z.map_or("—".into(), |z| format!("{z:+.2}")),
                c.sign_as_in_vivo.map_or("—", |s| if s { "yes" } else { "**no**" }),
            );
        }
    }
    if let Some(c) = &p.cartilage {
        let _ = writeln!(
            md,
            "\nPeak penetration of the contact pairs (the cartilage's compression): {:.3} mm, {:.0} % of the {:.2} mm of \
             talar and tibial cartilage together.",
            c.peak_penetration_mm,
            100.0 * c.fraction,
            c.cartilage_mm
        );
    }
    if !p.radii.is_empty() {
        let _ = writeln!(
            md,
            "\n| contact | talar sphere radius [mm] | talar dome, section: mean ± SD [mm] | z |\n|---|---:|---:|---:|"
        );
        for r in &p.radii {
            let _ = writeln!(
                md,
                "| {} | {:.2} | {}: {:.2} ± {:.2} | {:+.2} |",
                r.contact, r.radius_mm, r.region, r.mean_mm, r.sd_mm, r.z
            );
        }
    }
    for n in &p.midline {
        let _ = writeln!(
            md,
            "\nNote: {}'s {} attachment lies {:.2} mm across the sagittal plane from the {} side it belongs on \
             (z = {:.3} mm; accepted within {} mm).",
            n.ligament,
            n.attachment.to_uppercase(),
            n.z_mm.abs(),
            n.belongs,
            n.z_mm,
            crate::geometry::anatomy::SIDE_MARGIN_MM
        );
    }
    let signs = match p.signs_as_in_vivo {
        Some(true) => "every length change has its in-vivo sign",
        Some(false) => "some length change has the opposite sign to in vivo",
        None => "no length change could be read",
    };
    let _ = writeln!(md, "\nWorst |z| over the lengths and length changes: {:.2}; {signs}.\n", p.worst_abs_z);
}

/// Writes report.md in `dir` for a summary and its figures.
pub fn write_report(
    dir: &Path,
    summary: &Summary,
    figures: &[FigureFile],
    measured: Option<&super::measured::Overlay>,
) -> Result<()> {
    let mut md = String::new();
    let paper = paper_experiment(summary);
    let title = match paper {
        Ok(()) => "talus and Borucka & Ciszkiewicz (2019), side by side".to_string(),
        Err(_) => format!("talus report: experiment `{}`", summary.experiment),
    };
    let _ = writeln!(md, "# {title}\n");
    let _ = writeln!(
        md,
        "Experiment `{}`, law `{}`, atlas `{}`, talus {}. Written by `talus run` (or `talus plot`); \
         every talus number below comes from the files in this folder.\n",
        summary.experiment, summary.law, summary.atlas, summary.stamp.talus_version
    );
    if dir.join("spatial").join("report.md").is_file() {
        let _ = writeln!(md, "The experiment's six-degree-of-freedom sweeps have their own report: [spatial/report.md](spatial/report.md).\n");
    }
    match paper {
        Ok(()) => paper_table(&mut md, summary),
        Err(why) => {
            let _ = writeln!(
                md,
                "The paper's Section 3 table is given only for the paper's experiment (simulations sim1 at \
                 ±0.2 N·m, sim2 and sim3 at ±5 N·m in 51 steps, sim3 on a modified atlas): this one differs, as {why}."
            );
        }
    }
    // Where this run's atlas comes from, in its own words (the paper's geometry is unpublished).
    let fitted = FittedModel::from_file(dir.join("fitted.json")).ok();
    let source = fitted
        .as_ref()
        .map(|f| format!("`{}`: {}", f.atlas().meta.name, f.atlas().meta.source))
        .unwrap_or_else(|| format!("`{}`", summary.atlas));
    let _ = writeln!(md, "\nThe paper's geometry is unpublished. This run's atlas is {source}\n");
    if let Some(p) = &summary.plausibility {
        plausibility_table(&mut md, p);
    }
    if let Some(f) = &fitted {
        short_projections(&mut md, f);
    }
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
    let _ = writeln!(md);
    super::reduction::section(&mut md, &super::reduction::reductions(dir, summary)?, summary.simulations.len());
    if let Some(m) = measured {
        m.section(&mut md);
    }
    let _ = writeln!(md, "## Figures\n");
    for f in figures {
        let paper = if f.paper.is_empty() { String::new() } else { format!("{} analogue: ", f.paper) };
        let _ = writeln!(md, "### {}{}\n\n{}\n\n![{}](figures/{}.png)\n", paper, f.stem, f.caption, f.stem, f.stem);
    }
    write_atomic(&dir.join("report.md"), md.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_experiment_is_recognised_by_its_simulations() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/paper/summary.json");
        let summary: Summary = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        assert_eq!(paper_experiment(&summary), Ok(()));
        let mut other = summary.clone();
        other.simulations[1].steps = 41;
        assert_eq!(
            paper_experiment(&other),
            Err("its `sim2` prescribes moments -5 .. 5 in 41 steps, where the paper's runs −5 .. 5 N·m in 51".into())
        );
        let mut other = summary.clone();
        other.simulations[2].calibration = "base".into();
        assert_eq!(
            paper_experiment(&other),
            Err("its `sim3` does not modify the atlas, where the paper's moves PTT's TFS attachment".into())
        );
        let mut other = summary;
        other.simulations.remove(0);
        assert_eq!(paper_experiment(&other), Err("it has no simulation `sim1`".into()));
    }

    #[test]
    fn every_row_of_section3_names_an_output_of_the_paper_experiment() {
        let rows = section3();
        assert_eq!(rows.len(), 25);
        for p in &rows {
            assert!(["sim1", "sim2", "sim3"].contains(&p.output.simulation().unwrap()), "{}", p.output);
            assert!(p.value > 0.0 && matches!(p.relation, '=' | '<'));
        }
        // Every headline number is a reported value of Section 3.
        for h in HEADLINE {
            assert!(rows.iter().any(|p| p.output.to_string() == h && p.relation == '='), "{h}");
        }
    }

    #[test]
    fn headline_numbers_are_counted_within_their_tolerance() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/paper/summary.json");
        let mut summary: Summary = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let n = headline_within(&summary, 0.05);
        assert_eq!(headline_within(&summary, f64::INFINITY), 12);
        // Setting #1's dorsiflexion range to the paper's value puts it within any tolerance.
        let sim1 = &mut summary.simulations[0];
        let was_within = (sim1.dorsiflexion_deg.unwrap() / 10.79 - 1.0).abs() <= 0.05;
        sim1.dorsiflexion_deg = Some(10.79);
        assert_eq!(headline_within(&summary, 0.05), n + usize::from(!was_within));
        assert!(headline_within(&summary, 0.0) >= 1);
    }
}

//! The spatial sweeps' report (spatial/report.md, and what `talus run` prints): per sweep its
//! range and failures, the sectioning sequences' laxity and load share, and the planar
//! reduction measured under rotation.

use crate::experiment::spatial_summary::SpatialSummary;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn angles(a: Option<[f64; 3]>) -> String {
    a.map_or("-".into(), |a| format!("{:.2} / {:.2} / {:.2}", a[0], a[1], a[2]))
}

/// The report as Markdown: three tables and the convention.
pub fn markdown(summary: &SpatialSummary) -> String {
    let mut s =
        format!("# Spatial statics: {}\n\nAtlas `{}`, law {}.\n\n", summary.experiment, summary.atlas, summary.law);
    s.push_str(&format!("Angles: {}.\n\n", summary.convention));
    s.push_str("## Sweeps\n\nAngles are plantarflexion / inversion / internal rotation [deg] at the first and last value; forces act at each sweep's point (summary.json).\n\n");
    s.push_str(
        "| sweep | load | held PF [deg] | axial [N] | cut | values | at first | at last | failed | unstable |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for c in &summary.cases {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} .. {} {} ({}) | {} | {} | {} | {} |\n",
            c.name,
            c.load,
            opt(c.plantarflexion_deg, 1),
            c.axial_n,
            if c.cut.is_empty() { "-".into() } else { c.cut.join("+") },
            c.from,
            c.to,
            c.unit,
            c.steps,
            angles(c.angles_at_start_deg),
            angles(c.angles_at_end_deg),
            c.failed.len(),
            c.unstable_steps
        ));
    }
    if !summary.sectioning.is_empty() {
        s.push_str("\n## Sectioning\n\nWhat the sweep moves (its response: an angle [deg] or a translation [mm]) at its last value, its change from the first set, and the remaining ligaments' shares of their summed force there.\n\n");
        s.push_str("| sweep | held PF [deg] | at | cut | response | value | change | load share |\n|---|---|---|---|---|---|---|---|\n");
        for q in &summary.sectioning {
            for step in &q.steps {
                let shares: Vec<String> = step.shares.iter().map(|(n, v)| format!("{n} {:.0} %", 100.0 * v)).collect();
                s.push_str(&format!(
                    "| {} | {} | {} {} | {} | {} | {} | {} | {} |\n",
                    q.entry,
                    opt(q.plantarflexion_deg, 1),
                    q.at,
                    q.unit,
                    step.cut,
                    q.response,
                    opt(step.at_end, 2),
                    opt(step.change, 2),
                    shares.join(", ")
                ));
            }
        }
    }
    for r in &summary.reduction {
        s.push_str(&format!(
            "\n## The planar reduction under rotation: {} against {}\n\nOver {} steps the free 6-DOF sweep reaches {:.2} deg of inversion, {:.2} deg of internal rotation and {:.3} mm of tz at most (in magnitude); its plantarflexion differs from the 3D-cable parent's (planar motion) by {:.2} deg at most. Ligament forces are sagittal (|(Fx, Fy)|, the calibration's target measure).\n\n",
            r.spatial, r.planar, r.steps, r.max_abs_inversion_deg, r.max_abs_internal_rotation_deg, r.max_abs_tz_mm, r.max_plantarflexion_change_deg
        ));
        s.push_str("| ligament | max abs(6-DOF - parent) [N] | max abs(6-DOF - planar) [N] | last step: 6-DOF / parent / planar [N] |\n|---|---|---|---|\n");
        for l in &r.ligaments {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {} / {} / {} |\n",
                l.name,
                l.max_change_vs_parent_n,
                l.max_change_vs_planar_n,
                opt(l.at_end_n[0], 2),
                opt(l.at_end_n[1], 2),
                opt(l.at_end_n[2], 2)
            ));
        }
    }
    s
}

/// The figures' list for spatial/report.md: each with its caption, linked to its PNG.
pub(crate) fn figure_list(figures: &[super::markdown::FigureFile]) -> String {
    if figures.is_empty() {
        return String::new();
    }
    let mut s = "\n## Figures\n\n".to_string();
    for f in figures {
        s.push_str(&format!("- [{}](figures/{}.png): {}\n", f.stem, f.stem, f.caption));
    }
    s
}

/// Writes spatial/report.md into `dir` (a run's spatial folder): the report and the list of the
/// figures drawn.
pub(crate) fn write_report(
    dir: &std::path::Path,
    summary: &SpatialSummary,
    figures: &[super::markdown::FigureFile],
) -> crate::error::Result<()> {
    let mut report = markdown(summary);
    report.push_str(&figure_list(figures));
    crate::io::write_atomic(&dir.join("report.md"), report.as_bytes())
}

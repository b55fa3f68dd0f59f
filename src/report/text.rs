//! The printed tables: fits, simulations and statics notes for the terminal and report.md.

use std::fmt::Write as _;

use crate::calibration::ligament::FitReport;
use crate::calibration::tensile::LawFitReport;
use crate::experiment::summary::Summary;
use crate::experiment::ExperimentResult;
use crate::identify::IdentifyReport;
use crate::solver::statistics::Sigma;
use crate::statics::sweep::Control;
use crate::studies::analysis::{Analysis, MorrisMeasure, SobolIndex, SobolPair};
use crate::studies::design::Method;
use crate::studies::StudySummary;

fn opt(v: Option<f64>) -> String {
    v.map_or("failed".to_string(), |v| format!("{v:.2}"))
}

/// The per-ligament fits as a table, each line indented by `indent`: value ± standard error,
/// the A–B correlation, RMS residual, taut points, status and termination.
pub(crate) fn fit_table(fits: &[FitReport], indent: &str) -> String {
    // A fixed parameter says so (not ± 0); an error smaller than the value's last digit is
    // given to two significant digits rather than as zero.
    let pm = |v: f64, se: Option<f64>, digits: usize, fixed: bool| match se {
        _ if fixed => format!("{v:.digits$} (fixed)"),
        Some(se) if se != 0.0 && se.abs() < 0.5 * 10f64.powi(-(digits as i32)) => format!("{v:.digits$} ± {se:.1e}"),
        Some(se) => format!("{v:.digits$} ± {se:.digits$}"),
        None => format!("{v:.digits$}"),
    };
    // A correlation that would print as ±1.000000 gets the digits that show how far from 1 it is.
    let corr = |c: f64| {
        let gap = 1.0 - c.abs();
        let digits = if gap > 0.0 && gap < 5e-7 { ((-gap.log10()).ceil() as usize + 1).min(15) } else { 6 };
        format!("{c:.digits$}")
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{indent}{:<8} {:>21} {:>19} {:>9} {:>10} {:>5} {:>5}  status",
        "ligament", "A [N]", "B", "corr", "RMS [N]", "taut", "evals"
    );
    for f in fits {
        let mut notes = vec![f.termination.text.to_string()];
        notes.extend(f.statistics.caveat.clone());
        notes.extend(f.fixed.iter().map(|p| format!("{p} fixed")));
        if !f.tied_with.is_empty() {
            notes.push(format!("tied with {}", f.tied_with.join(", ")));
        }
        notes.extend(f.active_bounds.iter().map(|b| format!("bound {b} active")));
        if f.minima.len() > 1 {
            notes.push(format!("{} distinct minima", f.minima.len()));
        }
        let _ = writeln!(
            out,
            "{indent}{:<8} {:>21} {:>19} {:>9} {:>10.3e} {:>3}/{} {:>5}  {}; {}",
            f.name,
            pm(f.a, f.std_error_a, 5, f.fixed.iter().any(|p| p == "A")),
            pm(f.b, f.std_error_b, 3, f.fixed.iter().any(|p| p == "B")),
            f.correlation_ab.map_or("-".into(), corr),
            f.rms_residual_n,
            f.n_taut,
            f.n_points,
            f.evaluations,
            f.status.text(),
            notes.join("; ")
        );
    }
    out
}

/// The calibrations and simulations as a short table for the terminal.
pub fn table(summary: &Summary, result: &ExperimentResult) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "experiment {} (law {}, atlas {})", summary.experiment, summary.law, summary.atlas);
    for c in &result.calibrations {
        let _ = writeln!(
            out,
            "\ncalibration {}: mean peak 3D force {:.2} N over {} displacements",
            c.label,
            c.calibration.targets.mean_peak_force_3d(),
            c.fitted.settings().displacements_mm.len()
        );
        out.push_str(&fit_table(&c.calibration.fits, "  "));
    }
    let (forces, strains) = headline_ligaments(summary);
    let _ = writeln!(
        out,
        "\n{:<6} {:>15} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>7} {:>7} {:>9}",
        "sim",
        "M [N*m]",
        "dorsi",
        "plantar",
        "total",
        format!("{} [N]", forces[0]),
        format!("{} [N]", forces[1]),
        "con. [N]",
        format!("{} max", strains[0]),
        format!("{} max", strains[1]),
        "accepted"
    );
    for s in &summary.simulations {
        let range = match s.control {
            Control::Moment => format!("{} .. {}", opt_raw(s.from_nm), opt_raw(s.to_nm)),
            Control::Force => format!("{}..{} N", opt_raw(s.from_n), opt_raw(s.to_n)),
            Control::Angle => format!("{}..{} deg", opt_raw(s.from_deg), opt_raw(s.to_deg)),
        };
        let lig = |name: &str| s.ligaments.iter().find(|l| l.name == name);
        let force = |name: &str| lig(name).map_or("-".into(), |l| format!("{:.2}", l.peak_force_n));
        let strain = |name: &str| lig(name).map_or("-".into(), |l| format!("{:.2}%", 100.0 * l.peak_strain));
        let _ = writeln!(
            out,
            "{:<6} {:>15} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9.2} {:>7} {:>7} {:>6}/{}",
            s.name,
            range,
            opt(s.dorsiflexion_deg),
            opt(s.plantarflexion_deg),
            opt(s.total_range_deg),
            force(&forces[0]),
            force(&forces[1]),
            s.peak_contact_force_n,
            strain(&strains[0]),
            strain(&strains[1]),
            s.accepted_steps,
            s.steps
        );
    }
    let _ = writeln!(out, "\nangles in degrees (dorsiflexion at the most negative load, plantarflexion at the most positive); peak forces over the sweep");
    if let Some(p) = &summary.plausibility {
        out.push_str(&plausibility_line(p));
    }
    out.push_str(&statics_notes(summary));
    out
}

/// The ligaments the terminal table shows: the paper's (peak forces of ATT and PTT, peak
/// strains of the near-isometric TC and CF) where the atlas has them; otherwise, of the atlas's
/// own, the two with the largest peak force and the two taut ones with the smallest peak strain.
fn headline_ligaments(summary: &Summary) -> ([String; 2], [String; 2]) {
    let ligaments: Vec<_> = summary.simulations.iter().flat_map(|s| &s.ligaments).collect();
    let has = |n: &str| ligaments.iter().any(|l| l.name == n);
    if ["ATT", "PTT", "TC", "CF"].iter().all(|n| has(n)) {
        return (["ATT".into(), "PTT".into()], ["TC".into(), "CF".into()]);
    }
    // Each ligament's largest peak over the simulations, in atlas order.
    let mut peaks: Vec<(String, f64, f64)> = Vec::new();
    for l in &ligaments {
        match peaks.iter_mut().find(|p| p.0 == l.name) {
            Some(p) => (p.1, p.2) = (p.1.max(l.peak_force_n), p.2.max(l.peak_strain)),
            None => peaks.push((l.name.clone(), l.peak_force_n, l.peak_strain)),
        }
    }
    let pick = |order: Vec<&(String, f64, f64)>| {
        let name = |k: usize| order.get(k).map_or("-".to_string(), |p| p.0.clone());
        [name(0), name(1)]
    };
    let mut by_force: Vec<_> = peaks.iter().collect();
    by_force.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut by_strain: Vec<_> = peaks.iter().filter(|p| p.2 > 0.0).collect();
    by_strain.sort_by(|a, b| a.2.total_cmp(&b.2));
    (pick(by_force), pick(by_strain))
}

/// The atlas's anatomy in one line: each length's z, the worst |z| and the in-vivo signs.
fn plausibility_line(p: &crate::experiment::plausibility::Plausibility) -> String {
    let z: Vec<String> = p.lengths.iter().map(|l| format!("{} {:+.2}", l.ligament, l.z)).collect();
    let wrong: Vec<String> = p
        .changes
        .iter()
        .filter(|c| c.sign_as_in_vivo == Some(false))
        .map(|c| format!("{} into {}", c.ligament, c.end.as_str()))
        .collect();
    let signs = match (p.signs_as_in_vivo, wrong.is_empty()) {
        (None, _) => "no length change read".to_string(),
        (Some(_), true) => {
            format!("every length change along {} with its in-vivo sign", p.simulation.as_deref().unwrap_or("?"))
        }
        (Some(_), false) => format!("opposite to in vivo: {}", wrong.join(", ")),
    };
    format!("anatomy (z of the neutral lengths): {}; worst |z| {:.2}; {signs}\n", z.join(", "), p.worst_abs_z)
}

/// Snap-throughs, unstable equilibria and failed steps of every simulation, one line each;
/// empty when there are none.
pub(crate) fn statics_notes(summary: &Summary) -> String {
    let mut out = String::new();
    for s in &summary.simulations {
        for j in &s.snap_throughs {
            let _ = writeln!(out, "{}: {j}", s.name);
        }
        if !s.several_equilibria_nm.is_empty() {
            let _ = writeln!(
                out,
                "{}: at {} loads other equilibria exist besides the one followed from neutral: {} N*m",
                s.name,
                s.several_equilibria_nm.len(),
                list(s.several_equilibria_nm.iter().map(|m| m.to_string()))
            );
        }
        if !s.unstable_nm.is_empty() {
            let _ = writeln!(
                out,
                "{}: {} equilibria unstable under a constant moment (held by angle control), at {} N*m",
                s.name,
                s.unstable_nm.len(),
                list(s.unstable_nm.iter().map(|m| format!("{m:.4}")))
            );
        }
        for f in &s.failures {
            let unit = if s.control == Control::Angle { "deg" } else { "N*m" };
            let _ = writeln!(out, "{}: not accepted at {} {unit}: {}", s.name, f.at, f.reason);
        }
    }
    out
}

/// At most eight items, then how many more.
fn list(items: impl Iterator<Item = String>) -> String {
    let items: Vec<String> = items.collect();
    let mut text = items.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
    if items.len() > 8 {
        let _ = write!(text, " and {} more", items.len() - 8);
    }
    text
}

fn opt_raw(v: Option<f64>) -> String {
    v.map_or("failed".to_string(), |v| v.to_string())
}

/// What a study run found, for the terminal: counts, the first failures, and per output its
/// most influential parameters (or its distribution, for Monte Carlo).
pub(crate) fn study_report(summary: &StudySummary, method: Method, computed_now: usize, seconds: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(out,
        "study {} ({}): {} samples over {} parameters ({} factors), {} failed, {} partial, {} refused by the atlas check; {} computed now in {:.2} s ({:.0} samples/s)",
        summary.study,
        method.name(),
        summary.samples,
        summary.parameters.len(),
        summary.factors.len(),
        summary.failed,
        summary.partial,
        summary.refused,
        computed_now,
        seconds,
        computed_now as f64 / seconds
    );
    for (i, m) in &summary.failures {
        let _ = writeln!(out, "  sample {i} failed, partial or refused: {m}");
    }
    match &summary.analysis {
        Analysis::OneAtATime { effects } => {
            for o in &summary.outputs {
                let top: Vec<String> = effects
                    .iter()
                    .filter(|e| &e.output == o)
                    .take(5)
                    .map(|e| format!("{} {:+.4}/{:+.4}", e.parameter, e.plus - e.base, e.minus - e.base))
                    .collect();
                let _ = writeln!(out, "  {o}: {}", top.join(", "));
            }
        }
        Analysis::Local { derivatives } => {
            let _ = writeln!(out, "  exact derivatives at the atlas, largest change per scale first:");
            for o in &summary.outputs {
                let top: Vec<String> = derivatives
                    .iter()
                    .filter(|d| &d.output == o)
                    .take(5)
                    .map(|d| format!("{} {:+.4e}/unit", d.parameter, d.derivative))
                    .collect();
                let _ = writeln!(out, "  {o}: {}", top.join(", "));
            }
        }
        Analysis::MonteCarlo { statistics } => {
            for s in statistics {
                let _ = writeln!(
                    out,
                    "  {}: mean {:.4} [{:.4}, {:.4}], sd {:.4}, 95 % range [{:.4}, {:.4}] (n = {})",
                    s.output, s.mean, s.mean_ci.low, s.mean_ci.high, s.std_dev, s.percentiles[0], s.percentiles[6], s.n
                );
            }
        }
        Analysis::Morris { measures } => morris_lines(&mut out, &summary.outputs, measures),
        Analysis::Sobol { indices, pairs } => sobol_lines(&mut out, &summary.outputs, indices, pairs),
    }
    for w in &summary.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    out
}

/// Per output, the five factors of largest μ* (per unit of each factor's range) with their
/// intervals.
fn morris_lines(out: &mut String, outputs: &[String], measures: &[MorrisMeasure]) {
    let _ = writeln!(out, "  mu* per unit of each factor's range (SALib's), 95 % bootstrap interval:");
    for o in outputs {
        let mut m: Vec<_> = measures.iter().filter(|x| x.output == *o).collect();
        m.sort_by(|a, b| b.mu_star_range.total_cmp(&a.mu_star_range));
        let top: Vec<String> = m
            .iter()
            .take(5)
            .map(|x| {
                format!(
                    "{} {:.4} [{:.4}, {:.4}]",
                    x.parameter, x.mu_star_range, x.mu_star_range_ci.low, x.mu_star_range_ci.high
                )
            })
            .collect();
        let _ = writeln!(out, "  {o}: {}", top.join(", "));
    }
}

/// Per output, the five factors of largest ST with S1, and the three largest |S2| pairs.
fn sobol_lines(out: &mut String, outputs: &[String], indices: &[SobolIndex], pairs: &[SobolPair]) {
    let _ = writeln!(out, "  S1 and ST with 95 % bootstrap intervals, by ST:");
    for o in outputs {
        let mut m: Vec<_> = indices.iter().filter(|x| x.output == *o).collect();
        m.sort_by(|a, b| b.total_order.total_cmp(&a.total_order));
        let _ = writeln!(out, "  {o} (N = {}):", m.first().map_or(0, |x| x.n));
        for x in m.iter().take(5) {
            let _ = writeln!(out, "    {:<24} {}", x.parameter, x.text(3));
        }
        let mut p: Vec<_> = pairs.iter().filter(|x| x.output == *o).collect();
        p.sort_by(|a, b| b.second_order.abs().total_cmp(&a.second_order.abs()));
        for x in p.iter().take(3) {
            let _ = writeln!(
                out,
                "    S2 {} x {}: {:.3} [{:.3}, {:.3}]",
                x.first, x.second, x.second_order, x.second_order_ci.low, x.second_order_ci.high
            );
        }
    }
}

/// An identification's outcome, for the terminal: objective, each target against the atlas and
/// the identified atlas, the parameters that moved and the identifiability.
pub(crate) fn identify_report(report: &IdentifyReport) -> String {
    let mut out = String::new();
    let sensitivities = match report.sensitivities {
        Some(crate::experiment::sensitivity::DerivativeMethod::Exact) => {
            "exact sensitivities (dual numbers through the fits and the equilibria, planar and 6-DOF)"
        }
        Some(crate::experiment::sensitivity::DerivativeMethod::FiniteDifferences) => "forward-difference sensitivities",
        None => "no sensitivities",
    };
    let _ = writeln!(
        out,
        "identify {}: objective {:.6e} -> {:.6e} in {} iterations, {} pipeline runs, {:.1} s ({}; {} start(s); {sensitivities})",
        report.name,
        report.objective_start,
        report.objective_end,
        report.iterations,
        report.pipeline_runs,
        report.seconds,
        report.termination.text,
        report.starts
    );
    target_lines(&mut out, report);
    parameter_lines(&mut out, report);
    constraint_and_profile_lines(&mut out, report);
    let sv: Vec<String> = report.identifiability.singular_values.iter().map(|v| format!("{v:.3e}")).collect();
    let _ = writeln!(out, "\nsingular values of the sensitivities: {}", sv.join(" "));
    for d in &report.identifiability.undetermined {
        let comps: Vec<String> =
            d.iter().map(|(n, c)| if c.is_nan() { n.clone() } else { format!("{c:+.2}·{n}") }).collect();
        let _ = writeln!(out, "undetermined: {}", comps.join(" "));
    }
    out
}

/// Each target against the atlas and the identified atlas, and their RMS relative difference.
fn target_lines(out: &mut String, report: &IdentifyReport) {
    let _ = writeln!(
        out,
        "\n{:<34} {:>12} {:>12} {:>9} {:>12} {:>9}",
        "target", "value", "atlas", "diff", "identified", "diff"
    );
    for t in &report.targets {
        let atlas = t.atlas.map_or("failed".into(), |v| format!("{v:.4}"));
        let da = t.atlas_relative_difference.map_or("-".into(), |v| format!("{:+.1}%", 100.0 * v));
        let _ = writeln!(
            out,
            "{:<34} {:>12.4} {:>12} {:>9} {:>12.4} {:>8.1}%",
            t.output,
            t.target,
            atlas,
            da,
            t.identified,
            100.0 * t.identified_relative_difference
        );
    }
    let _ = writeln!(
        out,
        "RMS relative difference over the targets: {} with the atlas, {:.2} % identified",
        report.rms_relative_atlas.map_or("-".into(), |v| format!("{:.2} %", 100.0 * v)),
        100.0 * report.rms_relative_identified
    );
}

/// The parameters that moved, with their posterior sd where the posterior exists.
fn parameter_lines(out: &mut String, report: &IdentifyReport) {
    let _ = writeln!(
        out,
        "\n{:<22} {:>10} {:>10} {:>8} {:>12}",
        "parameter", "atlas", "identified", "shift", "posterior sd"
    );
    for p in report.parameters.iter().filter(|p| p.shift.abs() > 1e-6) {
        let _ = writeln!(
            out,
            "{:<22} {:>10.3} {:>10.3} {:>+8.3} {:>12}{}",
            p.name,
            p.atlas,
            p.identified,
            p.shift,
            p.posterior_sd.map_or("-".into(), |s| format!("{s:.3}")),
            if p.at_bound { "  (at bound)" } else { "" }
        );
    }
    if report.parameters.iter().all(|p| p.posterior_sd.is_none()) {
        let _ = writeln!(out, "posterior sd: none, the targets and priors leave a direction undetermined");
    }
}

/// Each constraint's range and value, then each profile's points.
fn constraint_and_profile_lines(out: &mut String, report: &IdentifyReport) {
    for c in &report.constraints {
        let range = format!(
            "[{}, {}]",
            c.min.map_or("-inf".into(), |v| format!("{v}")),
            c.max.map_or("inf".into(), |v| format!("{v}"))
        );
        let _ = writeln!(
            out,
            "constraint {} in {range}: {} with the atlas, {:.4} identified{}",
            c.output,
            c.atlas.map_or("-".into(), |v| format!("{v:.4}")),
            c.identified,
            if c.satisfied { "" } else { "  (VIOLATED)" }
        );
    }
    for pr in &report.profiles {
        let comps: Vec<String> = pr.direction.iter().map(|(n, c)| format!("{c:+.2}·{n}")).collect();
        let _ = writeln!(out, "\nprofile along {} (posterior sd {:.3}):", comps.join(" "), pr.posterior_sd);
        for pt in &pr.points {
            let _ = writeln!(
                out,
                "  t {:>+9.3}  objective {:.6e}  Laplace {:.6e}{}",
                pt.t,
                pt.objective,
                pt.laplace,
                if pt.converged { "" } else { "  (not converged)" }
            );
        }
    }
}

/// The report of `talus fit-law` (and of the Python package's `fit_law(...).report()`):
/// the fit table, then n, p, dof, RSS, R², the information criteria, how the covariance is
/// scaled, a caveat and the other minima of a multi-start. `source` names the data;
/// `weighted` says whether the data had a σ column.
pub fn law_fit_report(source: &str, report: &LawFitReport, weighted: bool, absolute_sigma: bool) -> String {
    let f = &report.fit;
    let st = &f.statistics;
    let mut out = format!("{source} ({} points), law {}\n", f.n_points, report.law.formula());
    out.push_str(&fit_table(std::slice::from_ref(f), ""));
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.6}"));
    let weighting = match (weighted, st.sigma) {
        (true, Sigma::Absolute) => format!(" (chi^2: weighted by 1/sigma_n; RMS {:.6e} in units of sigma)", st.rms),
        (true, Sigma::Relative) => format!(" (weighted by 1/sigma_n; RMS {:.6e} in units of sigma)", st.rms),
        (false, _) => String::new(),
    };
    // AIC and BIC as -2 ln L up to a constant: the profile over an unknown noise, or chi^2 for a
    // known one; AICc while n/p < 40 (Burnham & Anderson), where it is defined.
    let criterion = match st.criterion() {
        Some((name, v)) => format!("{name} = {v:.6}; BIC = {}", opt(st.bic)),
        None => format!("AICc undefined (n <= p + 1); AIC = {}; BIC = {}", opt(st.aic), opt(st.bic)),
    };
    let covariance = if absolute_sigma {
        "from the given sigma_n (absolute; the criteria in their known-noise form)"
    } else {
        "scaled by RSS/(n - p)"
    };
    let _ = writeln!(
        out,
        "n = {} informative points, p = {}, dof = {}; RSS = {:.6e}{weighting}; R^2 = {}; {criterion}; covariance {covariance}",
        st.n,
        st.p,
        st.dof,
        st.rss,
        opt(st.r_squared),
    );
    if let Some(caveat) = &st.caveat {
        let _ = writeln!(out, "caveat: {caveat}");
    }
    for m in f.minima.iter().skip(1) {
        let _ = writeln!(
            out,
            "other minimum: A = {}, B = {}, RSS = {:.6e} ({} starts)",
            m.params[0], m.params[1], m.rss, m.starts
        );
    }
    out
}

//! CSV tables: sweeps (sim*.csv), 3D targets (targets.csv) and fits (fitted.csv).

use crate::calibration::ligament::FitReport;
use crate::statics::model::{paper_angle_deg, PlanarModel};
use crate::statics::sweep::{Control, Sweep};
use crate::targets::Targets;

use crate::io::csv_bytes;

/// Shortest decimal that reads back to the same double.
fn num(v: f64) -> String {
    format!("{v}")
}

/// Header of a sweep table for this model.
pub fn sweep_header(model: &PlanarModel) -> Vec<String> {
    let mut h: Vec<String> =
        ["m_ext_nm", "theta_deg", "px_mm", "py_mm", "residual", "accepted"].map(String::from).into();
    h.extend(model.cables.iter().map(|c| format!("strain_{}", c.name)));
    h.extend(model.cables.iter().map(|c| format!("force_{}_n", c.name)));
    h.push("contact_force_n".into());
    h.extend(model.contacts.iter().map(|c| format!("penetration_{}_mm", c.name)));
    h.extend(
        [
            "stable",
            "min_eigenvalue",
            "stiffness_nm_per_rad",
            "equilibria",
            "method",
            "reason",
            "iterations",
            "evaluations",
        ]
        .map(String::from),
    );
    h
}

/// Text columns of a sweep table (everything else is a number or a boolean).
pub const SWEEP_TEXT_COLUMNS: [&str; 2] = ["method", "reason"];

/// Columns of a sweep table that may be empty in an accepted row (no census was asked for).
pub const SWEEP_OPTIONAL_COLUMNS: [&str; 1] = ["equilibria"];

/// One row per load (or prescribed angle): the external moment (the reaction under angle
/// control), pose in the paper's sense (θ \[deg\], plantarflexion positive), the residual
/// |ΣFx| + |ΣFy| + |ΣM|, per element strain, force and penetration, the stability under a
/// constant moment (smallest eigenvalue of the tangent stiffness, and the rotational stiffness
/// dM/dθ [N·m/rad]), the census's count of equilibria at the load, how it was solved, and for a load not accepted the reason, with NaN in
/// every result column.
pub fn sweep_csv(model: &PlanarModel, sweep: &Sweep) -> Vec<u8> {
    let header = sweep_header(model);
    let rows: Vec<Vec<String>> = sweep
        .points
        .iter()
        .map(|p| {
            let mut row = vec![num(p.m_ext_nm)];
            if p.accepted {
                let s = model.state(&p.q);
                // Under angle control the angle is the one prescribed, exactly as given.
                let theta = if sweep.control == Control::Angle { p.prescribed } else { paper_angle_deg(p.q[0]) };
                row.extend([num(theta), num(p.q[1]), num(p.q[2]), num(p.residual_l1), "true".into()]);
                row.extend(s.cables.iter().map(|c| num(c.strain)));
                row.extend(s.cables.iter().map(|c| num(c.force)));
                row.push(num(s.contact_force()));
                row.extend(s.contacts.iter().map(|c| num(c.penetration)));
            } else {
                let theta = if sweep.control == Control::Angle { num(p.prescribed) } else { "NaN".into() };
                row.extend([theta, "NaN".into(), "NaN".into(), num(p.residual_l1), "false".into()]);
                row.extend(std::iter::repeat_n("NaN".to_string(), 2 * model.cables.len() + 1 + model.contacts.len()));
            }
            match p.stability() {
                Some(st) => {
                    row.extend([st.stable().to_string(), num(st.min_eigenvalue), num(st.rotational_stiffness / 1000.0)])
                }
                None => row.extend(["NaN".into(), "NaN".into(), "NaN".into()]),
            }
            row.push(p.equilibria.map_or(String::new(), |n| n.to_string()));
            row.push(p.method.name().into());
            row.push(p.reason.map_or(String::new(), |r| r.name().into()));
            row.extend([p.iterations.to_string(), p.evaluations.to_string()]);
            row
        })
        .collect();
    csv_bytes(&header, rows)
}

/// One row per ligament and displacement (Section 2.3).
pub fn targets_csv(targets: &Targets) -> Vec<u8> {
    let header: Vec<String> =
        ["ligament", "dx_mm", "dy_mm", "dz_mm", "strain_3d", "force_3d_n", "force_3d_sag_n", "strain_2d"]
            .map(String::from)
            .into();
    let rows: Vec<Vec<String>> = targets
        .ligaments
        .iter()
        .flat_map(|l| {
            l.points.iter().map(move |p| {
                let d = p.displacement;
                vec![
                    l.name.clone(),
                    num(d[0]),
                    num(d[1]),
                    num(d[2]),
                    num(p.strain_3d),
                    num(p.force_3d),
                    num(p.force_3d_sag),
                    num(p.strain_2d),
                ]
            })
        })
        .collect();
    csv_bytes(&header, rows)
}

/// An optional number as text, empty when absent.
fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// One row per ligament fit: values, standard errors, correlation, goodness of fit, status.
pub fn fitted_csv(fits: &[FitReport]) -> Vec<u8> {
    let header: Vec<String> = [
        "ligament",
        "A_n",
        "B",
        "A_se_n",
        "B_se",
        "corr_AB",
        "start_A_n",
        "start_B",
        "rms_residual_n",
        "n_points",
        "n_taut",
        "dof",
        "r_squared",
        "aic",
        "aicc",
        "bic",
        "status",
        "caveat",
        "fixed",
        "tied_with",
        "active_bounds",
        "solver",
        "iterations",
        "evaluations",
        "termination",
    ]
    .map(String::from)
    .into();
    let rows: Vec<Vec<String>> = fits
        .iter()
        .map(|f| {
            let status = serde_json::to_value(f.status).expect("enum").as_str().unwrap_or_default().to_string();
            let solver =
                serde_json::to_value(f.termination.solver).expect("enum").as_str().unwrap_or_default().to_string();
            let st = &f.statistics;
            vec![
                f.name.clone(),
                num(f.a),
                num(f.b),
                opt(f.std_error_a),
                opt(f.std_error_b),
                opt(f.correlation_ab),
                num(f.start_a),
                num(f.start_b),
                num(f.rms_residual_n),
                f.n_points.to_string(),
                f.n_taut.to_string(),
                st.dof.to_string(),
                opt(st.r_squared),
                opt(st.aic),
                opt(st.aicc),
                opt(st.bic),
                status,
                st.caveat.clone().unwrap_or_default(),
                f.fixed.join(" "),
                f.tied_with.join(" "),
                f.active_bounds.join("; "),
                solver,
                f.iterations.to_string(),
                f.evaluations.to_string(),
                f.termination.code.to_string(),
            ]
        })
        .collect();
    csv_bytes(&header, rows)
}

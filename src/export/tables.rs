//! CSV tables: sweeps (sim*.csv), 3D targets (targets.csv) and fits (fitted.csv), written; and
//! sweeps and study samples read back, for the figures and the report.

use std::path::Path;

use crate::calibration::ligament::FitReport;
use crate::error::{Error, Result};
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

/// The accepted rows of a sweep CSV, by column.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepTable {
    /// Header names.
    pub columns: Vec<String>,
    /// Numeric rows (text columns read as NaN).
    pub rows: Vec<Vec<f64>>,
}

impl SweepTable {
    /// Reads a sweep CSV whole, keeping the accepted rows: it must hold `steps` rows (the
    /// summary's count), each with every column, and an accepted row's numbers must be finite.
    pub fn from_csv(path: &Path, steps: usize) -> Result<SweepTable> {
        let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "sweep CSV", message };
        let mut reader = csv::Reader::from_reader(std::io::Cursor::new(crate::io::read_bytes(path, "CSV")?));
        let columns: Vec<String> =
            reader.headers().map_err(|e| parse(e.to_string()))?.iter().map(String::from).collect();
        let accepted =
            columns.iter().position(|c| c == "accepted").ok_or_else(|| parse("no `accepted` column".into()))?;
        let mut rows = Vec::new();
        let mut count = 0;
        for record in reader.records() {
            let record = record.map_err(|e| parse(e.to_string()))?;
            count += 1;
            let line = record.position().map_or(0, |p| p.line());
            match record.get(accepted) {
                Some("true") => {}
                Some("false") => continue,
                v => return Err(parse(format!("line {line}: `accepted` = {v:?} is neither true nor false"))),
            }
            let row = record
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    _ if SWEEP_TEXT_COLUMNS.contains(&columns[i].as_str()) => Ok(f64::NAN),
                    "" if SWEEP_OPTIONAL_COLUMNS.contains(&columns[i].as_str()) => Ok(f64::NAN),
                    "true" => Ok(1.0),
                    "false" => Ok(0.0),
                    _ => v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        parse(format!(
                            "line {line}: `{}` = {v:?} is not a finite number in an accepted row",
                            columns[i]
                        ))
                    }),
                })
                .collect::<Result<Vec<f64>>>()?;
            rows.push(row);
        }
        if count != steps {
            return Err(parse(format!(
                "{count} rows where its summary.json has {steps} steps: the file is truncated or from another run"
            )));
        }
        Ok(SweepTable { columns, rows })
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

impl SweepTable {
    /// The `ok` rows of a study's samples.csv, by column (message column dropped); the file
    /// must hold `samples` rows, each with every column, and an `ok` row's numbers be finite.
    pub fn from_samples(path: &Path, samples: usize) -> Result<SweepTable> {
        let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "study samples CSV", message };
        let mut reader = csv::Reader::from_reader(std::io::Cursor::new(crate::io::read_bytes(path, "CSV")?));
        let all: Vec<String> = reader.headers().map_err(|e| parse(e.to_string()))?.iter().map(String::from).collect();
        let keep: Vec<usize> = (0..all.len()).filter(|&i| all[i] != "status" && all[i] != "message").collect();
        let mut rows = Vec::new();
        let mut count = 0;
        for record in reader.records() {
            let record = record.map_err(|e| parse(e.to_string()))?;
            count += 1;
            if record.get(1) != Some("ok") {
                continue;
            }
            let line = record.position().map_or(0, |p| p.line());
            let row = keep
                .iter()
                .map(|&i| {
                    let v = record.get(i).unwrap_or("");
                    v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        parse(format!("line {line}: `{}` = {v:?} is not a finite number in an `ok` row", all[i]))
                    })
                })
                .collect::<Result<Vec<f64>>>()?;
            rows.push(row);
        }
        if count != samples {
            return Err(parse(format!(
                "{count} rows where its summary.json has {samples} samples: the file is truncated or from another run"
            )));
        }
        Ok(SweepTable { columns: keep.iter().map(|&i| all[i].clone()).collect(), rows })
    }
}

//! CSV tables: sweeps (sim*.csv), 3D targets (targets.csv) and fits (fitted.csv), written; and
//! sweeps and study samples read back, for the figures and the report.
//!
//! Read by the csv crate's records, not its serde rows: a sweep's columns depend on the atlas
//! (a force and a strain per ligament), so no fixed struct holds a row, and a refusal names the
//! file, line, column and value, which serde's messages give only as a byte position.

use std::path::Path;

use crate::calibration::ligament::FitReport;
use crate::error::{Error, Result};
use crate::experiment::view::{PlanarSweep, Quantity, SweepView};
use crate::model::span::PlacementOf;
use crate::statics::model::PlanarModel;
use crate::statics::stability::rotational_stiffness;
use crate::statics::sweep::Sweep;
use crate::targets::Targets;

use crate::io::table::{Table, Values};

/// Header of a sweep table for this model.
fn sweep_header(model: &PlanarModel) -> Vec<String> {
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
            "unstable",
            "fx_n",
            "fy_n",
        ]
        .map(String::from),
    );
    h
}

/// Text columns of a sweep table (everything else is a number or a boolean).
pub(crate) const SWEEP_TEXT_COLUMNS: [&str; 2] = ["method", "reason"];

/// Columns of a sweep table that may be empty in an accepted row (no census was asked for).
pub(crate) const SWEEP_OPTIONAL_COLUMNS: [&str; 1] = ["equilibria"];

/// The columns of whether each step of a sweep was accepted, and its residual.
pub(crate) fn status_columns(t: &mut Table, view: &dyn SweepView) {
    t.push("residual", Values::Float((0..view.len()).map(|k| view.residual(k)).collect()));
    t.push("accepted", Values::Bool((0..view.len()).map(|k| Some(view.accepted(k))).collect()));
}

/// The columns every sweep table ends with, read through its view: whether each step's
/// equilibrium is stable (its symmetric stiffness on the free coordinates positive definite)
/// and that stiffness's smallest eigenvalue, a model's own columns (`own`), how the step was
/// solved, why it was not accepted, its cost, and whether it is unstable (a negative stiffness
/// beyond the relative rounding of [`crate::equilibrium::UNSTABLE_REL_TOL`]: free play at
/// neutral is neither stable nor unstable).
pub(crate) fn step_columns(t: &mut Table, view: &dyn SweepView, own: Vec<(String, Values)>) {
    let n = view.len();
    let eigen: Vec<Option<(f64, f64)>> = (0..n).map(|k| view.eigen(k)).collect();
    t.push("stable", Values::Bool(eigen.iter().map(|e| e.map(|e| e.0 > 0.0)).collect()));
    t.push("min_eigenvalue", Values::Float(eigen.iter().map(|e| e.map_or(f64::NAN, |e| e.0)).collect()));
    for (name, values) in own {
        t.push(name, values);
    }
    t.push("method", Values::Text((0..n).map(|k| view.method(k).name().into()).collect()));
    t.push("reason", Values::Text((0..n).map(|k| view.reason(k).map_or("", |r| r.name()).into()).collect()));
    t.push("iterations", Values::Count((0..n).map(|k| Some(u64::from(view.cost(k).0))).collect()));
    t.push("evaluations", Values::Count((0..n).map(|k| Some(u64::from(view.cost(k).1))).collect()));
    let unstable = |k: usize| eigen[k].is_some_and(|(min, norm)| crate::equilibrium::unstable(min, norm));
    t.push("unstable", Values::Bool((0..n).map(|k| view.accepted(k).then(|| unstable(k))).collect()));
}

/// One row per load (or prescribed angle): the external moment (the reaction under angle
/// control) and force, pose in the paper's sense (θ \[deg\], plantarflexion positive), the
/// residual |ΣFx| + |ΣFy| + |ΣM|, per element strain, force and penetration, the stability of
/// the equilibrium as its control holds it (`step_columns`; the rotational stiffness dM/dθ
/// [N·m/rad] with the translations balanced, negative where a constant moment could not hold
/// it), the census's count of equilibria at the load, how it was solved, and for a load not
/// accepted the reason, with NaN in every result column. Columns as `sweep_header` names them.
pub fn sweep_table(model: &PlanarModel, sweep: &Sweep) -> Table {
    let view = PlanarSweep { name: "", model, sweep };
    let points = &sweep.points;
    // Each accepted pose placed once (its sin and cos), each element's state made where its
    // columns are: no per-row state, so that a table costs little beside its sweep.
    let placed: Vec<Option<PlacementOf<f64>>> =
        points.iter().map(|p| p.accepted.then(|| PlacementOf::new([p.q[0], p.q[1], p.q[2]]))).collect();
    let at_each = |f: &dyn Fn(&PlacementOf<f64>) -> f64| -> Values {
        Values::Float(placed.iter().map(|at| at.as_ref().map_or(f64::NAN, f)).collect())
    };
    let accepted_q =
        |k: usize| Values::Float(points.iter().map(|p| if p.accepted { p.q[k] } else { f64::NAN }).collect());
    let mut t = Table::default();
    t.push("m_ext_nm", Values::Float(points.iter().map(|p| p.m_ext_nm).collect()));
    t.push(
        "theta_deg",
        Values::Float((0..view.len()).map(|k| view.read(k, Quantity::Angle(0)).unwrap_or(f64::NAN)).collect()),
    );
    t.push("px_mm", accepted_q(1));
    t.push("py_mm", accepted_q(2));
    status_columns(&mut t, &view);
    let (strains, forces): (Vec<Values>, Vec<Values>) = model
        .cables
        .iter()
        .map(|c| {
            let states = placed.iter().map(|at| at.as_ref().map(|at| c.state(at)));
            let (strain, force) = states.map(|s| s.map_or((f64::NAN, f64::NAN), |s| (s.strain, s.force))).unzip();
            (Values::Float(strain), Values::Float(force))
        })
        .unzip();
    for (c, strain) in model.cables.iter().zip(strains) {
        t.push(format!("strain_{}", c.name), strain);
    }
    for (c, force) in model.cables.iter().zip(forces) {
        t.push(format!("force_{}_n", c.name), force);
    }
    t.push("contact_force_n", at_each(&|at| model.contact_force(at)));
    for c in &model.contacts {
        t.push(format!("penetration_{}_mm", c.name), at_each(&|at| c.state(at).penetration));
    }
    let stiffness = points.iter().map(|p| p.stiffness.map_or(f64::NAN, |s| rotational_stiffness(&s) / 1000.0));
    let own = vec![
        ("stiffness_nm_per_rad".to_string(), Values::Float(stiffness.collect())),
        ("equilibria".to_string(), Values::Count(points.iter().map(|p| p.equilibria.map(|n| n as u64)).collect())),
    ];
    step_columns(&mut t, &view, own);
    t.push("fx_n", Values::Float(points.iter().map(|p| p.force_n.x).collect()));
    t.push("fy_n", Values::Float(points.iter().map(|p| p.force_n.y).collect()));
    debug_assert_eq!(t.columns.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(), sweep_header(model));
    t
}

/// [`sweep_table`] as CSV.
pub fn sweep_csv(model: &PlanarModel, sweep: &Sweep) -> Vec<u8> {
    sweep_table(model, sweep).to_csv()
}

/// One row per ligament and displacement (Section 2.3).
pub fn targets_table(targets: &Targets) -> Table {
    let rows: Vec<_> = targets.ligaments.iter().flat_map(|l| l.points.iter().map(move |p| (l, p))).collect();
    let float =
        |f: &dyn Fn(&crate::targets::TargetPoint) -> f64| Values::Float(rows.iter().map(|(_, p)| f(p)).collect());
    let mut t = Table::default();
    t.push("ligament", Values::Text(rows.iter().map(|(l, _)| l.name.clone().into()).collect()));
    for (k, axis) in ["dx_mm", "dy_mm", "dz_mm"].into_iter().enumerate() {
        t.push(axis, float(&|p| p.displacement[k]));
    }
    t.push("strain_3d", float(&|p| p.strain_3d));
    t.push("force_3d_n", float(&|p| p.force_3d));
    t.push("force_3d_sag_n", float(&|p| p.force_3d_sag));
    t.push("strain_2d", float(&|p| p.strain_2d));
    t
}

/// [`targets_table`] as CSV.
pub(crate) fn targets_csv(targets: &Targets) -> Vec<u8> {
    targets_table(targets).to_csv()
}

/// One row per ligament fit: values, standard errors, correlation, goodness of fit, status.
pub fn fitted_table(fits: &[FitReport]) -> Table {
    let text = |f: &dyn Fn(&FitReport) -> String| Values::Text(fits.iter().map(|r| f(r).into()).collect());
    let float = |f: &dyn Fn(&FitReport) -> f64| Values::Float(fits.iter().map(f).collect());
    let opt = |f: &dyn Fn(&FitReport) -> Option<f64>| Values::OptFloat(fits.iter().map(f).collect());
    let count = |f: &dyn Fn(&FitReport) -> u64| Values::Count(fits.iter().map(|r| Some(f(r))).collect());
    let kebab = |v: serde_json::Value| v.as_str().unwrap_or_default().to_string();
    let mut t = Table::default();
    t.push("ligament", text(&|f| f.name.clone()));
    t.push("A_n", float(&|f| f.a));
    t.push("B", float(&|f| f.b));
    t.push("A_se_n", opt(&|f| f.std_error_a));
    t.push("B_se", opt(&|f| f.std_error_b));
    t.push("corr_AB", opt(&|f| f.correlation_ab));
    t.push("start_A_n", float(&|f| f.start_a));
    t.push("start_B", float(&|f| f.start_b));
    t.push("rms_residual_n", float(&|f| f.rms_residual_n));
    t.push("n_points", count(&|f| f.n_points as u64));
    t.push("n_taut", count(&|f| f.n_taut as u64));
    t.push("dof", count(&|f| f.statistics.dof as u64));
    t.push("r_squared", opt(&|f| f.statistics.r_squared));
    t.push("aic", opt(&|f| f.statistics.aic));
    t.push("aicc", opt(&|f| f.statistics.aicc));
    t.push("bic", opt(&|f| f.statistics.bic));
    t.push("status", text(&|f| kebab(serde_json::to_value(f.status).expect("an enum serialises"))));
    t.push("caveat", text(&|f| f.statistics.caveat.clone().unwrap_or_default()));
    t.push("fixed", text(&|f| f.fixed.join(" ")));
    t.push("tied_with", text(&|f| f.tied_with.join(" ")));
    t.push("active_bounds", text(&|f| f.active_bounds.join("; ")));
    t.push("solver", text(&|f| kebab(serde_json::to_value(f.termination.solver).expect("an enum serialises"))));
    t.push("iterations", count(&|f| f.iterations));
    t.push("evaluations", count(&|f| f.evaluations));
    t.push("termination", text(&|f| f.termination.code.to_string()));
    t
}

/// [`fitted_table`] as CSV.
pub(crate) fn fitted_csv(fits: &[FitReport]) -> Vec<u8> {
    fitted_table(fits).to_csv()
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
        SweepTable::read(path, steps, &["m_ext_nm", "theta_deg", "px_mm", "py_mm"])
    }

    /// As [`SweepTable::from_csv`], for a sweep table whose `required` columns are given (a
    /// spatial sweep's, spatial/NAME.csv, has its own).
    pub fn read(path: &Path, steps: usize, required: &[&str]) -> Result<SweepTable> {
        let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "sweep CSV", message };
        let mut reader = csv::Reader::from_reader(std::io::Cursor::new(crate::io::read_bytes(path, "CSV")?));
        let columns: Vec<String> =
            reader.headers().map_err(|e| parse(e.to_string()))?.iter().map(String::from).collect();
        // The columns every reader of a sweep takes (figures, the report, measured data): one
        // missing would read as an empty curve.
        let find =
            |name: &str| columns.iter().position(|c| c == name).ok_or_else(|| parse(format!("no `{name}` column")));
        for name in required {
            find(name)?;
        }
        let accepted = find("accepted")?;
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

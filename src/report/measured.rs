//! A user's measurements (a cadaver test's θ–M curve, ligament forces) beside the model: the
//! CSV format, its validation, and the RMS difference to a simulation of a results folder.
//!
//! The format: a header, then one row per measured load. `m_ext_nm` (the external moment,
//! N·m, the paper's sign: negative dorsiflexion) is required; then any of `theta_deg` (the
//! paper's angle), `force_<LIG>_n` for the folder's ligaments and `contact_force_n`. An empty
//! cell is a quantity not measured at that load. Every other cell must be a finite number.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::experiment::summary::Summary;
use crate::formats::tables::SweepTable;

/// The file name under which `talus plot --measured` keeps a copy in the results folder.
pub(crate) const MEASURED_CSV: &str = "measured.csv";

/// Validated measurements.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The file read.
    pub path: PathBuf,
    /// The measured columns (after `m_ext_nm`).
    pub columns: Vec<String>,
    /// Per row: the load [N·m] and each column's value (None: not measured).
    pub rows: Vec<(f64, Vec<Option<f64>>)>,
}

impl Measured {
    /// Reads and validates a measurement CSV against the quantities a sweep has for
    /// `ligaments`. Errors name the file, the line, the column and the value.
    pub fn from_csv(path: &Path, ligaments: &[String]) -> Result<Measured> {
        let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "measurement CSV", message };
        let bytes = crate::io::read_bytes(path, "measurement CSV")?;
        let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(bytes.as_slice());
        let header: Vec<String> =
            reader.headers().map_err(|e| parse(e.to_string()))?.iter().map(String::from).collect();
        if header.first().map(String::as_str) != Some("m_ext_nm") {
            return Err(parse(format!(
                "the first column must be `m_ext_nm` (the external moment [N*m]), not {:?}",
                header.first().map_or("", String::as_str)
            )));
        }
        let allowed = |c: &str| {
            c == "theta_deg"
                || c == "contact_force_n"
                || c.strip_prefix("force_")
                    .and_then(|r| r.strip_suffix("_n"))
                    .is_some_and(|l| ligaments.iter().any(|n| n == l))
        };
        for (i, c) in header.iter().enumerate().skip(1) {
            if !allowed(c) {
                return Err(parse(format!(
                    "column {} `{c}` is not a measurable quantity: theta_deg, contact_force_n or force_<LIG>_n for {}",
                    i + 1,
                    ligaments.join(", ")
                )));
            }
            if header[..i].contains(c) {
                return Err(parse(format!("column `{c}` appears twice")));
            }
        }
        if header.len() < 2 {
            return Err(parse("no measured column after `m_ext_nm`".into()));
        }
        let mut rows = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| parse(e.to_string()))?;
            let line = record.position().map_or(0, |p| p.line());
            let number = |i: usize, v: &str| {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| parse(format!("line {line}: `{}` = {v:?} is not a finite number", header[i])))
            };
            let m = number(0, record.get(0).unwrap_or(""))?;
            let values = (1..header.len())
                .map(|i| match record.get(i).unwrap_or("") {
                    "" => Ok(None),
                    v => number(i, v).map(Some),
                })
                .collect::<Result<Vec<_>>>()?;
            rows.push((m, values));
        }
        if rows.is_empty() {
            return Err(parse("no rows: one per measured load".into()));
        }
        Ok(Measured { path: path.to_path_buf(), columns: header[1..].to_vec(), rows })
    }

    /// The (load, value) pairs of one column, where measured.
    pub fn series(&self, column: &str) -> Vec<(f64, f64)> {
        let Some(k) = self.columns.iter().position(|c| c == column) else { return Vec::new() };
        self.rows.iter().filter_map(|(m, v)| v[k].map(|y| (*m, y))).collect()
    }

    /// The simulation to compare with: `requested`, or the one whose load range holds the most
    /// measured loads (the first of equals); an error when none holds any.
    pub fn simulation(&self, summary: &Summary, requested: Option<&str>) -> Result<String> {
        let names: Vec<&str> = summary.simulations.iter().map(|s| s.name.as_str()).collect();
        if let Some(r) = requested {
            return names.iter().find(|n| **n == r).map(|n| n.to_string()).ok_or_else(|| {
                Error::argument("plot", "simulation", r, format!("must be one of {}", names.join(", ")))
            });
        }
        let held = |s: &crate::experiment::summary::SimulationSummary| {
            let (a, b) = (s.from_nm.unwrap_or(f64::NAN), s.to_nm.unwrap_or(f64::NAN));
            self.rows.iter().filter(|(m, _)| a.min(b) <= *m && *m <= a.max(b)).count()
        };
        let best = summary.simulations.iter().map(|s| (held(s), s)).fold(None, |best: Option<(usize, _)>, (n, s)| {
            if best.is_none_or(|(k, _)| n > k) {
                Some((n, s))
            } else {
                best
            }
        });
        match best {
            Some((n, s)) if n > 0 => Ok(s.name.clone()),
            _ => {
                let (lo, hi) =
                    self.rows.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (m, _)| (l.min(*m), h.max(*m)));
                Err(Error::invalid(
                    &self.path,
                    "m_ext_nm",
                    "range",
                    format!("{lo} .. {hi} N*m"),
                    &format!(
                        "no simulation's loads reach it ({}): name the simulation to compare with",
                        names.join(", ")
                    ),
                ))
            }
        }
    }
}

/// One measured quantity against the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The column.
    pub column: String,
    /// Points within the model's accepted loads.
    pub compared: usize,
    /// Points outside them (not compared).
    pub outside: usize,
    /// RMS of model − measured, in the column's unit.
    pub rms: f64,
    /// Largest |model − measured|.
    pub max_abs: f64,
}

/// A model curve of one column against the load, sorted by load, for [`ModelCurve::at`].
pub(crate) struct ModelCurve(Vec<(f64, f64)>);

impl ModelCurve {
    /// `column` of the table's accepted steps against `m_ext_nm`; None if either is missing.
    pub fn of(table: &SweepTable, column: &str) -> Option<ModelCurve> {
        let (ms, vs) = (table.column("m_ext_nm")?, table.column(column)?);
        let mut pts: Vec<(f64, f64)> = ms.into_iter().zip(vs).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Some(ModelCurve(pts))
    }

    /// The value at load `m`, interpolated linearly between the steps; None outside them.
    pub fn at(&self, m: f64) -> Option<f64> {
        let pts = &self.0;
        let k = pts.partition_point(|p| p.0 < m);
        match (k.checked_sub(1).map(|i| pts[i]), pts.get(k)) {
            (_, Some(&(x, y))) if x == m => Some(y),
            (Some((x0, y0)), Some(&(x1, y1))) => Some(y0 + (y1 - y0) * (m - x0) / (x1 - x0)),
            _ => None,
        }
    }
}

/// The folder's ligament names, as its summary lists them: the columns a measurement may have.
pub(crate) fn ligament_names(summary: &Summary) -> Vec<String> {
    summary.simulations.first().map(|s| s.ligaments.iter().map(|l| l.name.clone()).collect()).unwrap_or_default()
}

/// Every measured column against the simulation's table.
pub fn compare(measured: &Measured, table: &SweepTable) -> Vec<Comparison> {
    measured
        .columns
        .iter()
        .map(|c| {
            let points = measured.series(c);
            let curve = ModelCurve::of(table, c);
            let d: Vec<f64> = points.iter().filter_map(|&(m, y)| curve.as_ref()?.at(m).map(|v| v - y)).collect();
            Comparison {
                column: c.clone(),
                compared: d.len(),
                outside: points.len() - d.len(),
                rms: (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt(),
                max_abs: d.iter().fold(0.0, |a: f64, x| a.max(x.abs())),
            }
        })
        .collect()
}

/// The measurements kept in a results folder, the simulation they are compared with, and the
/// comparison: what the figures and the report show.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// The measurements.
    pub measured: Measured,
    /// The simulation compared with.
    pub simulation: String,
    /// Its accepted steps.
    pub table: SweepTable,
    /// Per measured column.
    pub comparisons: Vec<Comparison>,
}

impl Overlay {
    /// The folder's `measured.csv` against `simulation` (or the first that spans it); None
    /// when the folder holds no measurements.
    pub fn load(dir: &Path, summary: &Summary, simulation: Option<&str>) -> Result<Option<Overlay>> {
        let path = dir.join(MEASURED_CSV);
        if !path.is_file() {
            return Ok(None);
        }
        let measured = Measured::from_csv(&path, &ligament_names(summary))?;
        let simulation = measured.simulation(summary, simulation)?;
        let steps = summary.simulations.iter().find(|s| s.name == simulation).map_or(0, |s| s.steps);
        let table = SweepTable::from_csv(&dir.join(format!("{simulation}.csv")), steps)?;
        let comparisons = compare(&measured, &table);
        Ok(Some(Overlay { measured, simulation, table, comparisons }))
    }

    /// report.md's section on the measurements.
    pub(crate) fn section(&self, md: &mut String) {
        use std::fmt::Write as _;
        let _ = writeln!(
            md,
            "## Measured data
"
        );
        let _ = writeln!(
            md,
            "`{MEASURED_CSV}` (the measurements this folder keeps, drawn with its figures) against {}: the model's value at each measured load is interpolated linearly between its accepted steps; loads outside them are not compared.
",
            self.simulation
        );
        let _ = writeln!(
            md,
            "| quantity | points compared | outside the sweep | RMS of model − measured | largest difference |
|---|---:|---:|---:|---:|"
        );
        for c in &self.comparisons {
            let unit = if c.column == "theta_deg" { "deg" } else { "N" };
            let (rms, max) = if c.compared == 0 {
                ("—".to_string(), "—".to_string())
            } else {
                (format!("{:.3} {unit}", c.rms), format!("{:.3} {unit}", c.max_abs))
            };
            let _ = writeln!(md, "| {} | {} | {} | {rms} | {max} |", c.column, c.compared, c.outside);
        }
        let _ = writeln!(md);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("m.csv");
        std::fs::write(&p, text).unwrap();
        p
    }

    fn names() -> Vec<String> {
        ["ATT", "PTT"].map(String::from).to_vec()
    }

    #[test]
    fn a_measurement_file_is_read_with_its_gaps() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "m_ext_nm, theta_deg, force_PTT_n\n-1, -10.5, 80\n0, 0,\n1, 12,\n");
        let m = Measured::from_csv(&p, &names()).unwrap();
        assert_eq!(m.columns, vec!["theta_deg", "force_PTT_n"]);
        assert_eq!(m.series("force_PTT_n"), vec![(-1.0, 80.0)]);
        assert_eq!(m.series("theta_deg").len(), 3);
    }

    #[test]
    fn a_bad_measurement_file_names_its_fault() {
        let dir = tempfile::tempdir().unwrap();
        for (text, expected) in [
            ("theta_deg,m_ext_nm\n1,2\n", "the first column must be `m_ext_nm`"),
            ("m_ext_nm,force_XYZ_n\n1,2\n", "column 2 `force_XYZ_n` is not a measurable quantity"),
            ("m_ext_nm,theta_deg,theta_deg\n1,2,3\n", "column `theta_deg` appears twice"),
            ("m_ext_nm\n1\n", "no measured column"),
            ("m_ext_nm,theta_deg\n", "no rows"),
            ("m_ext_nm,theta_deg\n1,2\n2,NaN\n", "line 3: `theta_deg` = \"NaN\" is not a finite number"),
            ("m_ext_nm,theta_deg\n,2\n", "line 2: `m_ext_nm` = \"\" is not a finite number"),
            ("m_ext_nm,theta_deg\n1,2,3\n", "found record with 3 fields"),
        ] {
            let p = write(dir.path(), text);
            let e = Measured::from_csv(&p, &names()).unwrap_err().to_string();
            assert!(e.contains(expected) && e.contains("m.csv"), "{text:?}: {e}");
        }
    }

    #[test]
    fn the_model_is_interpolated_between_its_steps_and_not_beyond() {
        let t = SweepTable {
            columns: vec!["m_ext_nm".into(), "theta_deg".into()],
            rows: vec![vec![1.0, 10.0], vec![-1.0, -10.0], vec![0.0, 0.0]],
        };
        let curve = ModelCurve::of(&t, "theta_deg").unwrap();
        assert_eq!(curve.at(0.5), Some(5.0));
        assert_eq!(curve.at(-1.0), Some(-10.0));
        assert_eq!(curve.at(1.0), Some(10.0));
        assert_eq!(curve.at(1.5), None);
        assert!(ModelCurve::of(&t, "force_ATT_n").is_none());
        let measured = Measured {
            path: "m.csv".into(),
            columns: vec!["theta_deg".into()],
            rows: vec![(0.5, vec![Some(6.0)]), (-0.5, vec![Some(-3.0)]), (2.0, vec![Some(1.0)])],
        };
        let c = compare(&measured, &t);
        assert_eq!((c[0].compared, c[0].outside), (2, 1));
        assert!((c[0].rms - (2.5f64).sqrt()).abs() < 1e-15 && c[0].max_abs == 2.0, "{c:?}");
    }
}

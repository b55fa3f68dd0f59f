//! A ligament law fitted to a user's own tensile-test data (`talus fit-law`): a CSV of strain
//! and force, optionally with the force's standard deviation per row.

use std::path::Path;

use serde::Serialize;

use super::ligament::{fit_group, FitReport, GroupMember, Member};
use crate::error::{Error, Result};
use crate::io::stamp::{Layout, Stamp};
use crate::model::law::Law;
use crate::solver::driver::SolverSettings;
use crate::solver::statistics::Sigma;

/// Largest force a tensile test may report \[N\].
const MAX_FORCE_N: f64 = 1e12;

/// Largest strain a tensile test may report (a fraction).
const MAX_STRAIN: f64 = 1e3;

/// Tensile-test points: strain (fraction, 0.01 = 1 %), force \[N\], and σ of the force \[N\].
#[derive(Clone, Debug, PartialEq)]
pub struct TensileData {
    /// The data's name (its file).
    pub name: String,
    /// Strains (fractions).
    pub strain: Vec<f64>,
    /// Forces \[N\].
    pub force: Vec<f64>,
    /// Standard deviation of each force \[N\], if given.
    pub sigma: Option<Vec<f64>>,
}

impl TensileData {
    /// Reads a CSV with a header naming `strain` and `force_n`, and optionally `sigma_n`;
    /// errors name the file, line and column.
    pub fn from_csv(path: &Path) -> Result<TensileData> {
        let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "tensile CSV", message };
        let mut bytes = crate::io::read_bytes(path, "tensile CSV")?;
        // A byte-order mark (spreadsheets write one) is not part of the first column's name.
        if bytes.starts_with(b"\xEF\xBB\xBF") {
            bytes.drain(..3);
        }
        let mut reader =
            csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(std::io::Cursor::new(bytes));
        let headers = reader.headers().map_err(|e| parse(e.to_string()))?.clone();
        let column = |name: &str| headers.iter().position(|h| h == name);
        for name in ["strain", "force_n", "sigma_n"] {
            if headers.iter().filter(|h| *h == name).count() > 1 {
                return Err(parse(format!("the header names `{name}` twice")));
            }
        }
        let (Some(ci), Some(fi)) = (column("strain"), column("force_n")) else {
            return Err(parse(format!(
                "the header must name `strain` and `force_n` columns; it has {:?}",
                headers.iter().collect::<Vec<_>>()
            )));
        };
        let si = column("sigma_n");
        let (mut strain, mut force, mut sigma) = (Vec::new(), Vec::new(), Vec::new());
        for record in reader.records() {
            let record = record.map_err(|e| parse(e.to_string()))?;
            let line = record.position().map_or(0, |p| p.line());
            let value = |i: usize, name: &str| -> Result<f64> {
                let text = record.get(i).unwrap_or("");
                let v: f64 =
                    text.parse().map_err(|_| parse(format!("line {line}: `{name}` = {text:?} is not a number")))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(parse(format!("line {line}: `{name}` = {text} must be finite")))
                }
            };
            strain.push(value(ci, "strain")?);
            force.push(value(fi, "force_n")?);
            if let Some(si) = si {
                let s = value(si, "sigma_n")?;
                if s <= 0.0 {
                    return Err(parse(format!("line {line}: `sigma_n` = {s} must be > 0")));
                }
                sigma.push(s);
            }
        }
        if strain.len() < 2 {
            return Err(parse(format!("{} data rows; a two-parameter law needs at least 2", strain.len())));
        }
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let data = TensileData { name, strain, force, sigma: si.map(|_| sigma) };
        data.check(path)?;
        Ok(data)
    }

    /// Whether a ligament law can describe the data: Err if it cannot (no tension at a
    /// positive strain, a constant force or strain), else the warnings (negative forces,
    /// tension at no strain, strains that look like percent). `source` names the data in errors.
    pub fn check(&self, source: &Path) -> Result<Vec<String>> {
        let refuse =
            |field: &str, value: String, reason: &str| Error::invalid(source, "tensile data", field, value, reason);
        let range =
            |v: &[f64]| v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let (f_lo, f_hi) = range(&self.force);
        let (e_lo, e_hi) = range(&self.strain);
        if self.strain.len() != self.force.len() || self.sigma.as_ref().is_some_and(|s| s.len() != self.strain.len()) {
            return Err(refuse(
                "strain",
                format!("{} values", self.strain.len()),
                "the strains, forces and sigmas need one value per point",
            ));
        }
        if self.strain.len() < 2 {
            return Err(refuse(
                "strain",
                format!("{} values", self.strain.len()),
                "a two-parameter law needs at least 2 points",
            ));
        }
        // The column and row of the first bad value (rows count from 0 after the header).
        let columns = [("strain", &self.strain[..]), ("force_n", &self.force[..])];
        for (name, values) in columns.into_iter().chain(self.sigma.as_deref().map(|s| ("sigma_n", s))) {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(refuse(&format!("{name}[{i}]"), values[i].to_string(), "every value must be finite"));
            }
        }
        if let Some((i, s)) = self.sigma.iter().flatten().enumerate().find(|(_, s)| **s <= 0.0) {
            return Err(refuse(&format!("sigma_n[{i}]"), s.to_string(), "every sigma must be > 0"));
        }
        if f_lo.abs().max(f_hi.abs()) > MAX_FORCE_N {
            return Err(refuse(
                "force_n",
                format!("{:?}", if f_hi.abs() > f_lo.abs() { f_hi } else { f_lo }),
                "must be within ±1e12 N",
            ));
        }
        if e_lo.abs().max(e_hi.abs()) > MAX_STRAIN {
            return Err(refuse(
                "strain",
                format!("{:?}", if e_hi.abs() > e_lo.abs() { e_hi } else { e_lo }),
                "must be within ±1000 (a fraction: 0.01 = 1 %)",
            ));
        }
        if f_lo == f_hi {
            return Err(refuse(
                "force_n",
                format!("{f_lo} in every row"),
                "a constant force carries no stiffness: a ligament law cannot describe it",
            ));
        }
        if e_lo == e_hi {
            return Err(refuse("strain", format!("{e_lo} in every row"), "a single strain cannot determine a law"));
        }
        if !self.strain.iter().zip(&self.force).any(|(&e, &f)| e > 0.0 && f > 0.0) {
            return Err(refuse(
                "force_n",
                format!("{f_lo} .. {f_hi}"),
                "no row has force_n > 0 at strain > 0: a tension-only law (F > 0 only for eps > 0) cannot describe it",
            ));
        }
        let mut warnings = Vec::new();
        let negative = self.force.iter().filter(|&&f| f < 0.0).count();
        if negative > 0 {
            warnings.push(format!(
                "{negative} row(s) have force_n < 0 (down to {f_lo} N), which a tension-only law cannot reach"
            ));
        }
        let unstrained = self.strain.iter().zip(&self.force).filter(|(&e, &f)| e <= 0.0 && f > 0.0).count();
        if unstrained > 0 {
            warnings.push(format!("{unstrained} row(s) have force_n > 0 at strain <= 0, where the law's force is 0"));
        }
        if e_hi > 1.0 {
            warnings.push(format!("the largest strain is {e_hi} (> 1, a doubled length): strains look like percent; give fractions (0.01 = 1 %)"));
        }
        Ok(warnings)
    }

    /// A start for (A, B) read off the data: the largest point lies on the law.
    fn default_start(&self, law: Law) -> [f64; 2] {
        let (e_max, f_max) = self.strain.iter().zip(&self.force).fold((0.0f64, 0.0f64), |(e, f), (&x, &y)| {
            if x > e {
                (x, y.max(f))
            } else {
                (e, f.max(y))
            }
        });
        let e_max = e_max.max(1e-3);
        let f_max = f_max.max(1e-3);
        match law {
            Law::Funk => [f_max / 5f64.exp_m1(), 5.0 / e_max],
            Law::Literal => [f_max / 4f64.exp(), 5.0 / e_max],
            Law::Blankevoort => [f_max / (0.75 * e_max), e_max / 4.0],
        }
    }
}

/// The layout of `talus fit-law --out`'s JSON.
pub const LAYOUT: Layout = Layout { name: "fit-law", version: 1 };

/// What `talus fit-law` reports.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LawFitReport {
    /// Its layout ([`LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The data file.
    pub data: String,
    /// The law fitted.
    pub law: Law,
    /// The law's formula.
    pub formula: String,
    /// How the covariance is scaled.
    pub sigma: Sigma,
    /// The fit and its statistics.
    pub fit: FitReport,
    /// What in the data the law cannot describe (negative forces, percent strains…).
    pub warnings: Vec<String>,
}

/// Fits `law` to the data from `start` (or the data's own start), with positive parameters.
pub fn fit_law(
    data: &TensileData,
    law: Law,
    start: Option<[f64; 2]>,
    solver: &SolverSettings,
    absolute_sigma: bool,
) -> Result<LawFitReport> {
    let warnings = data.check(Path::new(&data.name))?;
    if let Some(s) = start.filter(|s| !s.iter().all(|v| v.is_finite() && *v > 0.0)) {
        return Err(Error::argument(
            "fit-law",
            "start",
            format!("{},{}", s[0], s[1]),
            "A and B must be finite and > 0 (the fit keeps them positive)",
        ));
    }
    let start = start.unwrap_or_else(|| data.default_start(law));
    let weight = match &data.sigma {
        Some(s) => s.iter().map(|v| 1.0 / v).collect(),
        None => vec![1.0; data.strain.len()],
    };
    let sigma = if absolute_sigma { Sigma::Absolute } else { Sigma::Relative };
    if absolute_sigma && data.sigma.is_none() {
        return Err(Error::Config {
            setting: "absolute_sigma",
            value: "true".into(),
            reason: "needs a `sigma_n` column",
        });
    }
    let member = GroupMember {
        name: data.name.clone(),
        member: Member { strain: data.strain.clone(), target: data.force.clone(), weight },
        literature: start,
        fixed: [None; 2],
        start_b: None,
    };
    let fit = fit_group(law, &[member], [false; 2], &[[0.0, f64::INFINITY]; 2], solver, sigma)
        .map_err(|e| e.within(format!("fitting the {} law to {} from A, B = {start:?}", law.name(), data.name)))?
        .remove(0);
    Ok(LawFitReport {
        stamp: LAYOUT.stamp(),
        data: data.name.clone(),
        law,
        formula: law.formula().to_string(),
        sigma,
        fit,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("specimen.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn every_law_recovers_its_parameters_from_its_own_curve() {
        for (law, truth) in [(Law::Funk, [2.0, 30.0]), (Law::Literal, [5.0, 25.0]), (Law::Blankevoort, [800.0, 0.03])] {
            let mut text = String::from("strain,force_n\n");
            for i in 1..=12 {
                let e = 0.01 * i as f64;
                text.push_str(&format!("{e},{}\n", law.force(truth, e)));
            }
            let (_d, path) = write(&text);
            let data = TensileData::from_csv(&path).unwrap();
            let r = fit_law(&data, law, None, &SolverSettings::default(), false).unwrap();
            assert!((r.fit.a / truth[0] - 1.0).abs() < 1e-8, "{law:?}: {:?}", r.fit);
            assert!((r.fit.b / truth[1] - 1.0).abs() < 1e-8, "{law:?}: {:?}", r.fit);
        }
    }

    #[test]
    fn a_bad_row_names_its_line_and_column() {
        let (_d, path) = write("strain,force_n\n0.01,1.0\n0.02,abc\n");
        let e = TensileData::from_csv(&path).unwrap_err().to_string();
        assert!(
            e.contains("specimen.csv") && e.contains("line 3") && e.contains("force_n") && e.contains("abc"),
            "{e}"
        );
        let (_d, path) = write("eps,F\n0.01,1.0\n");
        assert!(TensileData::from_csv(&path).unwrap_err().to_string().contains("`strain` and `force_n`"));
        let (_d, path) = write("strain,force_n,sigma_n\n0.01,1.0,0\n0.02,2,1\n");
        assert!(TensileData::from_csv(&path).unwrap_err().to_string().contains("sigma_n"));
        let (_d, path) = write("strain,force_n\n0.01,nan\n0.02,1\n");
        assert!(TensileData::from_csv(&path).unwrap_err().to_string().contains("finite"));
    }

    #[test]
    fn data_given_in_memory_name_the_column_and_row_of_a_bad_value() {
        let field = |strain: Vec<f64>, force: Vec<f64>, sigma: Option<Vec<f64>>| match (TensileData {
            name: "d".into(),
            strain,
            force,
            sigma,
        })
        .check(Path::new("d"))
        {
            Err(Error::Invalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(vec![0.01, f64::NAN, 0.03], vec![1.0, 2.0, 3.0], None), "strain[1]");
        assert_eq!(field(vec![0.01, 0.02, 0.03], vec![1.0, 2.0, f64::INFINITY], None), "force_n[2]");
        assert_eq!(field(vec![0.01, 0.02], vec![1.0, 2.0], Some(vec![1.0, f64::NAN])), "sigma_n[1]");
        assert_eq!(field(vec![0.01, 0.02], vec![1.0, 2.0], Some(vec![0.0, 1.0])), "sigma_n[0]");
    }

    #[test]
    fn data_a_law_cannot_describe_is_refused_or_warned_about() {
        for (text, expect) in [
            ("strain,force_n\n0.01,-1\n0.02,-2\n0.03,-5\n", "no row has force_n > 0 at strain > 0"),
            ("strain,force_n\n0.01,5\n0.02,5\n0.03,5\n", "a constant force"),
            ("strain,force_n\n0.02,1\n0.02,2\n", "a single strain"),
        ] {
            let (_d, path) = write(text);
            let e = TensileData::from_csv(&path).unwrap_err().to_string();
            assert!(e.contains("specimen.csv") && e.contains(expect), "{e}");
        }
        let (_d, path) = write("strain,force_n\n1,0.5\n2,2\n3,4\n4,8\n5,-1\n");
        let data = TensileData::from_csv(&path).unwrap();
        let r = fit_law(&data, Law::Funk, None, &SolverSettings::default(), false).unwrap();
        assert!(r.warnings.iter().any(|w| w.contains("look like percent")), "{:?}", r.warnings);
        assert!(r.warnings.iter().any(|w| w.contains("force_n < 0")), "{:?}", r.warnings);
    }

    #[test]
    fn known_sigma_gives_the_absolute_covariance() {
        let truth = [2.0, 30.0];
        let mut text = String::from("strain,force_n,sigma_n\n");
        for (i, noise) in [0.3, -0.2, 0.1, 0.25, -0.3, 0.05, -0.1, 0.2].iter().enumerate() {
            let e = 0.02 * (i + 1) as f64;
            text.push_str(&format!("{e},{},0.5\n", Law::Funk.force(truth, e) + noise));
        }
        let (_d, path) = write(&text);
        let data = TensileData::from_csv(&path).unwrap();
        let rel = fit_law(&data, Law::Funk, None, &SolverSettings::default(), false).unwrap();
        let abs = fit_law(&data, Law::Funk, None, &SolverSettings::default(), true).unwrap();
        assert_eq!(rel.fit.a, abs.fit.a);
        // se_abs / se_rel = 1 / sqrt(χ²/(n − p)).
        let chi2_dof = rel.fit.statistics.rss / 6.0;
        let ratio = abs.fit.std_error_a.unwrap() / rel.fit.std_error_a.unwrap();
        assert!((ratio - 1.0 / chi2_dof.sqrt()).abs() < 1e-10, "{ratio} vs {}", 1.0 / chi2_dof.sqrt());
    }
}

//! The NIST StRD nonlinear-regression datasets (27 problems, two starts each): parsing of the
//! original `.dat` files, the models over [`Real`] (exact Jacobians by dual numbers), and the
//! log relative error of each run against the certified values.

use std::path::Path;

use nalgebra::DVector;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::solver::dual::{AutoDiff, Real, Residuals};
use crate::solver::lm::{minimize, LevenbergMarquardt, LmTermination};
use crate::solver::statistics::{FitStatistics, Sigma};
use argmin::core::Jacobian;

/// The 27 datasets in NIST's order of difficulty (lower, average, higher).
pub const DATASETS: [&str; 27] = [
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b", "Kirby2", "Hahn1",
    "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d", "Roszman1", "ENSO", "MGH09", "Thurber",
    "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43", "Bennett5",
];

/// One dataset as NIST certifies it.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The dataset's name (`Misra1a`…).
    pub name: String,
    /// Start 1 (far) and start 2 (near).
    pub starts: [Vec<f64>; 2],
    /// Certified parameter values.
    pub certified: Vec<f64>,
    /// Certified standard deviations of the parameters.
    pub certified_sd: Vec<f64>,
    /// Certified residual sum of squares.
    pub certified_rss: f64,
    /// Predictors per observation (one, or two for Nelson).
    pub x: Vec<Vec<f64>>,
    /// Responses (log y for Nelson, whose model is written for log y).
    pub y: Vec<f64>,
}

/// The model of a dataset, f(b; x).
fn model<T: Real>(name: &str, b: &[T], x: &[f64]) -> T {
    let c = T::c;
    let t = x[0];
    let poly = |k: &[T]| k.iter().rev().fold(c(0.0), |acc, &bk| acc * t + bk);
    let two_pi_x = 2.0 * std::f64::consts::PI * t;
    match name {
        "Misra1a" | "BoxBOD" => b[0] * (c(1.0) - (b[1] * -t).exp()),
        "Chwirut1" | "Chwirut2" => (b[0] * -t).exp() / (b[1] + b[2] * t),
        "Lanczos1" | "Lanczos2" | "Lanczos3" => {
            b[0] * (b[1] * -t).exp() + b[2] * (b[3] * -t).exp() + b[4] * (b[5] * -t).exp()
        }
        "Gauss1" | "Gauss2" | "Gauss3" => {
            let g = |h: T, mu: T, w: T| {
                let z = (c(t) - mu) / w;
                h * (-(z * z)).exp()
            };
            b[0] * (b[1] * -t).exp() + g(b[2], b[3], b[4]) + g(b[5], b[6], b[7])
        }
        "DanWood" => b[0] * (b[1] * t.ln()).exp(),
        "Misra1b" => b[0] * (c(1.0) - (b[1] * (t / 2.0) + 1.0).powi(-2)),
        "Kirby2" => poly(&b[0..3]) / (c(1.0) + b[3] * t + b[4] * (t * t)),
        "Hahn1" | "Thurber" => poly(&b[0..4]) / (c(1.0) + (b[4] + (b[5] + b[6] * t) * t) * t),
        "Nelson" => b[0] - b[1] * x[0] * (b[2] * -x[1]).exp(),
        "MGH17" => b[0] + b[1] * (b[3] * -t).exp() + b[2] * (b[4] * -t).exp(),
        "Misra1c" => b[0] * (c(1.0) - (b[1] * (2.0 * t) + 1.0).powf(-0.5)),
        "Misra1d" => b[0] * b[1] * t / (b[1] * t + 1.0),
        "Roszman1" => b[0] - b[1] * t - (b[2] / (c(t) - b[3])).atan() / std::f64::consts::PI,
        "ENSO" => {
            let wave = |cos_k: T, sin_k: T, period: T| {
                let a = c(two_pi_x) / period;
                cos_k * a.cos() + sin_k * a.sin()
            };
            b[0] + wave(b[1], b[2], c(12.0)) + wave(b[4], b[5], b[3]) + wave(b[7], b[8], b[6])
        }
        "MGH09" => b[0] * (b[1] * t + t * t) / (b[2] * t + b[3] + t * t),
        "Rat42" => b[0] / ((b[1] - b[2] * t).exp() + 1.0),
        "MGH10" => b[0] * (b[1] / (b[2] + t)).exp(),
        "Eckerle4" => {
            let z = (c(t) - b[2]) / b[1];
            b[0] / b[1] * (z * z * -0.5).exp()
        }
        "Rat43" => b[0] / (((b[1] - b[2] * t).exp() + 1.0).ln() / b[3]).exp(),
        "Bennett5" => b[0] * (-(b[1] + t).ln() / b[2]).exp(),
        // Dataset::from_file and bundled refuse any name outside DATASETS, all matched above.
        other => unreachable!("unknown NIST model {other}"),
    }
}

/// Residuals y_i − f(b; x_i) of a dataset.
#[derive(Clone, Debug)]
pub struct NistProblem<'a>(pub &'a Dataset);

impl Residuals for NistProblem<'_> {
    fn n_params(&self) -> usize {
        self.0.certified.len()
    }
    fn n_residuals(&self) -> usize {
        self.0.y.len()
    }
    fn eval<T: Real>(&self, b: &[T], out: &mut [T]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = T::c(self.0.y[i]) - model(&self.0.name, b, &self.0.x[i]);
        }
    }
}

/// Reads `lines A to B` from a header line such as "Data (lines 61 to 74)".
fn line_range(lines: &[&str], label: &str, path: &Path) -> Result<(usize, usize)> {
    let bad = |why: &str| Error::Parse { path: path.into(), format: "NIST StRD", message: format!("{label}: {why}") };
    let line =
        lines.iter().find(|l| l.contains(label) && l.contains("lines")).ok_or_else(|| bad("header line missing"))?;
    // A number too long for usize is no line of this file: refused below like any other.
    let nums: Vec<Option<usize>> =
        line.split(|c: char| !c.is_ascii_digit()).filter(|s| !s.is_empty()).map(|s| s.parse().ok()).collect();
    match nums.as_slice() {
        [Some(a), Some(b)] if 1 <= *a && a <= b && *b <= lines.len() => Ok((*a, *b)),
        _ => Err(bad(&format!("cannot read the line range in {line:?} (lines 1 to {} of this file)", lines.len()))),
    }
}

/// A finite number of line `line`: NaN, infinities and overflowing literals are refused here,
/// where the file and line can be named, not later as residuals the solver cannot start from.
fn number(tok: &str, path: &Path, line: usize) -> Result<f64> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        parsed => Err(Error::Parse {
            path: path.into(),
            format: "NIST StRD",
            message: format!(
                "line {line}: {tok:?} is {}",
                if parsed.is_ok() { "not a finite number" } else { "not a number" }
            ),
        }),
    }
}

macro_rules! bundle {
    ($($name:literal),*) => {
        [$(($name, include_str!(concat!("../../data/nist-strd/", $name, ".dat")))),*]
    };
}

/// The 27 original `.dat` files, bundled in the binary (data/nist-strd/, public domain; their
/// SHA-256 sums are in data/nist-strd/SHA256SUMS and checked by the tests).
const BUNDLED: [(&str, &str); 27] = bundle!(
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b", "Kirby2", "Hahn1",
    "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d", "Roszman1", "ENSO", "MGH09", "Thurber",
    "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43", "Bennett5"
);

impl Dataset {
    /// One of the 27 datasets as bundled in the binary.
    pub fn bundled(name: &str) -> Result<Dataset> {
        let path = Path::new("data/nist-strd").join(format!("{name}.dat"));
        let text = BUNDLED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| Error::Parse {
            path: path.clone(),
            format: "NIST StRD",
            message: format!("unknown dataset {name:?}"),
        })?;
        Dataset::from_text(text, &path)
    }

    /// Parses one original `.dat` file (CRLF, trailing blanks and all).
    pub fn from_file(path: &Path) -> Result<Dataset> {
        let text = crate::io::read_text(path, "NIST dataset")?;
        Dataset::from_text(&text, path)
    }

    /// Parses the text of a `.dat` file; `path` names it (and its stem the dataset).
    pub fn from_text(text: &str, path: &Path) -> Result<Dataset> {
        let lines: Vec<&str> = text.lines().map(|l| l.trim_end()).collect();
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let (s0, s1) = line_range(&lines, "Starting Values", path)?;
        let (c0, c1) = line_range(&lines, "Certified Values", path)?;
        let (d0, d1) = line_range(&lines, "Data", path)?;
        let (mut start1, mut start2, mut certified, mut certified_sd) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, line) in lines.iter().enumerate().take(s1).skip(s0 - 1) {
            let toks: Vec<&str> = line.split_whitespace().collect();
            if toks.len() != 6 || toks[1] != "=" {
                return Err(Error::Parse {
                    path: path.into(),
                    format: "NIST StRD",
                    message: format!("line {}: expected `bK = start1 start2 value sd`", k + 1),
                });
            }
            for (slot, tok) in [&mut start1, &mut start2, &mut certified, &mut certified_sd].into_iter().zip(&toks[2..])
            {
                slot.push(number(tok, path, k + 1)?);
            }
        }
        let rss_line = lines[c0 - 1..c1]
            .iter()
            .position(|l| l.starts_with("Residual Sum of Squares:"))
            .map(|i| c0 + i)
            .ok_or_else(|| Error::Parse {
                path: path.into(),
                format: "NIST StRD",
                message: "no residual sum of squares".into(),
            })?;
        let certified_rss = number(lines[rss_line - 1].rsplit(' ').next().unwrap_or_default(), path, rss_line)?;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (k, line) in lines.iter().enumerate().take(d1).skip(d0 - 1) {
            let vals = line.split_whitespace().map(|t| number(t, path, k + 1)).collect::<Result<Vec<_>>>()?;
            let Some((&response, predictors)) = vals.split_first() else { continue };
            y.push(if name == "Nelson" { response.ln() } else { response });
            x.push(predictors.to_vec());
        }
        if !DATASETS.contains(&name.as_str()) {
            return Err(Error::Parse {
                path: path.into(),
                format: "NIST StRD",
                message: format!("unknown dataset {name:?}"),
            });
        }
        Ok(Dataset { name, starts: [start1, start2], certified, certified_sd, certified_rss, x, y })
    }
}

/// Log relative error −log10(|x − c| / |c|), capped at 11 (the certified values' digits).
pub fn lre(x: f64, c: f64) -> f64 {
    let err = if c == 0.0 { x.abs() } else { ((x - c) / c).abs() };
    if !err.is_finite() {
        return 0.0;
    }
    if err == 0.0 {
        11.0
    } else {
        (-err.log10()).clamp(0.0, 11.0)
    }
}

/// The outcome of one dataset from one start.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct NistRow {
    /// The dataset.
    pub dataset: String,
    /// Which of NIST's two starts (1 or 2).
    pub start: usize,
    /// LM iterations.
    pub iterations: u64,
    /// Residual evaluations.
    pub evaluations: u64,
    /// Smallest log relative error of the parameters (digits).
    pub min_lre_params: f64,
    /// LRE of the RSS, or None where the certified RSS is below what the data's rounding
    /// resolves (Lanczos1; then `rss` is checked against an absolute floor instead).
    pub lre_rss: Option<f64>,
    /// Min LRE of the standard deviations from the covariance; for Lanczos1 (see `lre_rss`)
    /// computed with the certified residual variance.
    pub min_lre_sd: f64,
    /// Residual sum of squares reached.
    pub rss: f64,
    /// Why LM stopped.
    pub termination: LmTermination,
}

/// An RSS below this fraction of Σy² is at the rounding level of the data themselves.
pub(crate) const RSS_FLOOR_REL: f64 = 1e-20;

/// Fits a dataset from start 1 or 2 with `solver` and grades it against the certified values.
pub fn certify(data: &Dataset, start: usize, solver: LevenbergMarquardt) -> Result<NistRow> {
    let problem = AutoDiff(NistProblem(data));
    let x0 = DVector::from_vec(data.starts[start - 1].clone());
    let context = format!("NIST {} start {start}", data.name);
    let r = minimize(problem.clone(), x0, solver, 100_000).map_err(|e| e.within(&context))?;
    let jac = problem.jacobian(&r.x).map_err(|e| Error::solver(&context, e))?;
    let stats = FitStatistics::new(&jac, &r.residuals, Some(&data.y), Sigma::Relative);
    let min_lre_params = r.x.iter().zip(&data.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
    let sum_y2: f64 = data.y.iter().map(|v| v * v).sum();
    let lre_rss = (data.certified_rss > RSS_FLOOR_REL * sum_y2).then(|| lre(r.rss, data.certified_rss));
    // Where the certified RSS is below the data's resolution, standard deviations (∝ sqrt(RSS))
    // are graded on (JᵀJ)⁻¹ alone: rescaled to the certified residual variance.
    let rescale = if lre_rss.is_some() { 1.0 } else { (data.certified_rss / r.rss).sqrt() };
    let min_lre_sd = match stats.std_errors() {
        Some(se) => se.iter().zip(&data.certified_sd).map(|(s, c)| lre(s * rescale, *c)).fold(11.0, f64::min),
        None => 0.0,
    };
    Ok(NistRow {
        dataset: data.name.clone(),
        start,
        iterations: r.iterations,
        evaluations: r.evaluations,
        min_lre_params,
        lre_rss,
        min_lre_sd,
        rss: r.rss,
        termination: r.termination,
    })
}

/// The solver settings used for certification: MINPACK's algorithm with tolerances at the
/// limit of double precision.
pub fn certification_solver() -> LevenbergMarquardt {
    LevenbergMarquardt::new()
        .with_ftol(1e-15)
        .and_then(|s| s.with_xtol(1e-15))
        .and_then(|s| s.with_max_evaluations(100_000))
        .expect("constant settings are valid")
}

//! Calibration (Section 2.3): 3D targets, then the planar (A, B) of every ligament (Eq. 10),
//! with bounds, fixed and tied parameters as options.

pub mod fitted;
pub mod ligament;
pub mod sensitivity;
pub mod tensile;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::model::law::Law;
use crate::solver::driver::SolverSettings;
use crate::solver::statistics::Sigma;
use crate::targets::{Targets, PAPER_DISPLACEMENTS_MM};
use ligament::{fit_group, FitReport, GroupMember, LawBounds, Member};

/// A or B of a ligament law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
pub enum LawParam {
    /// The scale A \[N\].
    A,
    /// The exponent B (or the toe strain, for Blankevoort).
    B,
}

impl LawParam {
    /// 0 for A, 1 for B.
    pub fn index(self) -> usize {
        match self {
            LawParam::A => 0,
            LawParam::B => 1,
        }
    }
}

/// Bounds of one parameter; a missing side is unbounded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    /// Lower bound, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// Upper bound, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
}

impl Bound {
    fn pair(&self) -> [f64; 2] {
        [self.lower.unwrap_or(f64::NEG_INFINITY), self.upper.unwrap_or(f64::INFINITY)]
    }
}

/// Bounds of A and B for every ligament; by default both are positive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Bounds of A \[N\].
    #[serde(rename = "A")]
    pub a: Bound,
    /// Bounds of B.
    #[serde(rename = "B")]
    pub b: Bound,
}

impl Default for Bounds {
    fn default() -> Self {
        let positive = Bound { lower: Some(0.0), upper: None };
        Bounds { a: positive, b: positive }
    }
}

/// A parameter held fixed: at `value`, or at its literature value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Fixed {
    /// The ligament.
    pub ligament: String,
    /// Which parameter is held.
    pub parameter: LawParam,
    /// Its value; None holds the literature value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
}

/// One parameter shared by several ligaments, which are then fitted together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Tie {
    /// The shared parameter.
    pub parameter: LawParam,
    /// The ligaments that share it (two or more).
    pub ligaments: Vec<String>,
}

/// What a calibration needs besides the atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSettings {
    /// The ligament law fitted.
    pub law: Law,
    /// TCS translations of the 3D model \[mm\].
    #[serde(deserialize_with = "crate::geometry::atlas::points")]
    pub displacements_mm: Vec<[f64; 3]>,
    /// Solver and its tolerances.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Bounds of A and B.
    #[serde(default)]
    pub bounds: Bounds,
    /// Parameters held fixed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed: Vec<Fixed>,
    /// Parameters shared by ligaments.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tied: Vec<Tie>,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        CalibrationSettings {
            law: Law::Funk,
            displacements_mm: PAPER_DISPLACEMENTS_MM.to_vec(),
            solver: SolverSettings::default(),
            bounds: Bounds::default(),
            fixed: Vec::new(),
            tied: Vec::new(),
        }
    }
}

impl CalibrationSettings {
    /// Each bound of A and B a number (±inf for none), the lower below the upper.
    fn check_bounds(&self, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<()> {
        for (name, b) in [("bounds.A", self.bounds.a), ("bounds.B", self.bounds.b)] {
            let [lo, hi] = b.pair();
            for (end, v) in [("lower", lo), ("upper", hi)] {
                if v.is_nan() {
                    return Err(bad(
                        &format!("{name}.{end}"),
                        "NaN".into(),
                        "must be a number (give ±inf for no bound)",
                    ));
                }
            }
            if lo >= hi {
                return Err(bad(name, format!("{{ lower = {lo:?}, upper = {hi:?} }}"), "needs lower < upper"));
            }
        }
        Ok(())
    }

    /// Checks the settings against an atlas; `path` names the file they came from.
    pub fn validate(&self, atlas: &Atlas, path: &Path) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Error::Invalid {
            path: path.to_path_buf(),
            entry: "calibration".into(),
            field: field.into(),
            value,
            reason: reason.into(),
        };
        if self.displacements_mm.is_empty() {
            return Err(bad("displacements_mm", "[]".into(), "at least one displacement is required"));
        }
        for (j, d) in self.displacements_mm.iter().enumerate() {
            if d.iter().any(|v| !v.is_finite()) {
                return Err(bad(&format!("displacements_mm[{j}]"), format!("{d:?}"), "must be finite"));
            }
        }
        self.solver.validate().map_err(|e| match e {
            Error::Config { setting, value, reason } => bad(&format!("solver.{setting}"), value, reason),
            other => other,
        })?;
        self.check_bounds(&bad)?;
        let known = |l: &str| atlas.ligament_index(l).is_some();
        let mut seen = std::collections::HashSet::new();
        for (k, f) in self.fixed.iter().enumerate() {
            if !known(&f.ligament) {
                return Err(bad(
                    &format!("fixed[{k}].ligament"),
                    format!("{:?}", f.ligament),
                    "no such ligament in the atlas",
                ));
            }
            if let Some(v) = f.value.filter(|v| !v.is_finite()) {
                return Err(bad(&format!("fixed[{k}].value"), v.to_string(), "must be finite"));
            }
            if !seen.insert((f.ligament.clone(), f.parameter)) {
                return Err(bad(&format!("fixed[{k}]"), format!("{:?}", f.ligament), "fixed twice"));
            }
        }
        let mut tied = std::collections::HashSet::new();
        for (k, t) in self.tied.iter().enumerate() {
            if t.ligaments.len() < 2 {
                return Err(bad(
                    &format!("tied[{k}].ligaments"),
                    format!("{:?}", t.ligaments),
                    "a tie needs two or more ligaments",
                ));
            }
            for l in &t.ligaments {
                if !known(l) {
                    return Err(bad(
                        &format!("tied[{k}].ligaments"),
                        format!("{l:?}"),
                        "no such ligament in the atlas",
                    ));
                }
                if !tied.insert(l.clone()) {
                    return Err(bad(
                        &format!("tied[{k}].ligaments"),
                        format!("{l:?}"),
                        "a ligament can be in one tie only",
                    ));
                }
            }
            let fixed_values: Vec<_> =
                self.fixed.iter().filter(|f| f.parameter == t.parameter && t.ligaments.contains(&f.ligament)).collect();
            if fixed_values.len() > 1 {
                return Err(bad(
                    &format!("tied[{k}]"),
                    format!("{:?}", t.ligaments),
                    "fix a tied parameter on one ligament only",
                ));
            }
        }
        Ok(())
    }
}

/// The targets and the per-ligament fits of one atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The 3D targets of every ligament (Section 2.3).
    pub targets: Targets,
    /// The per-ligament fits, in atlas order.
    pub fits: Vec<FitReport>,
}

impl Calibration {
    /// Planar [A, B] per ligament, in atlas order.
    pub fn params(&self) -> Vec<[f64; 2]> {
        self.fits.iter().map(|f| [f.a, f.b]).collect()
    }
}

/// Computes the 3D targets and fits every ligament (or tied group) from its literature values;
/// settings that do not fit the atlas (a tie or a fixed value naming no ligament of it, empty
/// or non-finite displacements, crossed bounds) are an error, never a panic.
pub fn calibrate(atlas: &Atlas, settings: &CalibrationSettings) -> Result<Calibration> {
    calibrate_reusing(atlas, settings, &[])
}

/// As [`calibrate`], reusing the fit of every untied ligament whose spec is identical in one of
/// `previous` (atlas, calibration) pairs made with the same settings: an experiment whose
/// simulation moves one attachment re-fits that ligament only. The fit depends on the spec,
/// the law, the displacements and the solver settings alone, so the result is the same.
pub(crate) fn calibrate_reusing(
    atlas: &Atlas,
    settings: &CalibrationSettings,
    previous: &[(&Atlas, &Calibration)],
) -> Result<Calibration> {
    settings.validate(atlas, Path::new("calibration settings"))?;
    let targets = Targets::compute(atlas, settings.law, &settings.displacements_mm);
    for (spec, t) in atlas.ligaments.iter().zip(&targets.ligaments) {
        if let Some(p) = t.points.iter().find(|p| !(p.force_3d.is_finite() && p.force_3d_sag.is_finite())) {
            return Err(Error::invalid(
                "atlas",
                &format!("ligament {}", spec.name),
                "A",
                format!("{:?} (B = {:?})", spec.a, spec.b),
                &format!(
                    "the 3D force at the displacement {:?} mm overflows ({}): A or B is too large",
                    p.displacement, p.force_3d
                ),
            ));
        }
    }
    let fit_context = |i: usize| {
        let spec = &atlas.ligaments[i];
        format!("fitting ligament {} (literature A = {:?}, B = {:?})", spec.name, spec.a, spec.b)
    };
    let bounds: LawBounds = [settings.bounds.a.pair(), settings.bounds.b.pair()];
    let member = |i: usize| {
        let spec = &atlas.ligaments[i];
        let t = &targets.ligaments[i];
        let mut fixed = [None; 2];
        for f in settings.fixed.iter().filter(|f| f.ligament == spec.name) {
            fixed[f.parameter.index()] = Some(f.value.unwrap_or([spec.a, spec.b][f.parameter.index()]));
        }
        GroupMember {
            name: spec.name.clone(),
            member: Member::new(
                t.points.iter().map(|p| p.strain_2d).collect(),
                t.points.iter().map(|p| p.force_3d_sag).collect(),
            ),
            literature: [spec.a, spec.b],
            fixed,
            start_b: t.strain_mapped_b(settings.law, spec.b),
        }
    };
    let mut fits: Vec<Option<FitReport>> = vec![None; atlas.ligaments.len()];
    for tie in &settings.tied {
        let idx: Vec<usize> = tie.ligaments.iter().filter_map(|l| atlas.ligament_index(l)).collect();
        let members: Vec<GroupMember> = idx.iter().map(|&i| member(i)).collect();
        let mut flags = [false; 2];
        flags[tie.parameter.index()] = true;
        let reports = fit_group(settings.law, &members, flags, &bounds, &settings.solver, Sigma::Relative)
            .map_err(|e| e.within(format!("fitting the ligaments tied in {:?}", tie.ligaments)))?;
        for (i, report) in idx.into_iter().zip(reports) {
            fits[i] = Some(report);
        }
    }
    for (i, slot) in fits.iter_mut().enumerate() {
        if slot.is_some() {
            continue;
        }
        let spec = &atlas.ligaments[i];
        let reused = previous.iter().find_map(|(a, c)| {
            let j = a.ligament_index(&spec.name)?;
            (a.ligaments[j] == *spec && c.fits[j].tied_with.is_empty()).then(|| c.fits[j].clone())
        });
        *slot = match reused {
            Some(fit) => Some(fit),
            None => fit_group(settings.law, &[member(i)], [false; 2], &bounds, &settings.solver, Sigma::Relative)
                .map_err(|e| e.within(fit_context(i)))?
                .pop(),
        };
    }
    Ok(Calibration { targets, fits: fits.into_iter().map(|f| f.expect("every ligament fitted")).collect() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_that_do_not_fit_the_atlas_are_an_error_not_a_panic() {
        let atlas =
            Atlas::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019.toml")).unwrap();
        let tie: Tie = toml::from_str("parameter = \"B\"\nligaments = [\"XYZ\", \"ABC\"]").unwrap();
        let settings = CalibrationSettings { tied: vec![tie], ..CalibrationSettings::default() };
        let e = calibrate(&atlas, &settings).unwrap_err().to_string();
        assert!(e.contains("tied[0].ligaments") && e.contains("XYZ"), "{e}");
        let settings = CalibrationSettings { displacements_mm: vec![], ..CalibrationSettings::default() };
        assert!(calibrate(&atlas, &settings).is_err());
        assert!(calibrate(&atlas, &CalibrationSettings::default()).is_ok());
    }
}

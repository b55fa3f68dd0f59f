//! The `[[spatial]]` entries of an experiment: sweeps of the atlas's 3D model in six degrees
//! of freedom ([`crate::spatial`]), each expanded over its prescribed plantarflexion angles and
//! its sectioning sequence, and what they show: ranges, laxity and load share per cut, and how
//! far the sagittal sweep leaves the plane against the planar model (spatial/summary.json).

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::Experiment;
use crate::equilibrium::{decimal_steps, MAX_MOMENT_NM, MAX_STEPS};
use crate::error::{Error, Result};
use crate::io::stamp::Layout;
use crate::spatial::equilibrium::{Held, SpatialSolver, FREE, PLANAR};
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::{Chart, ALPHA};
use crate::spatial::sweep::{spatial_sweep, Axis, SpatialLoading, SpatialSweep};

/// The layout of spatial/summary.json.
pub const LAYOUT: Layout = Layout { name: "spatial-summary", version: 1 };

/// The folder of a run that holds the spatial sweeps.
pub const FOLDER: &str = "spatial";

/// Which coordinates a spatial sweep leaves free.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// All six (a prescribed plantarflexion holds α).
    #[default]
    Six,
    /// The planar reduction: rotations about x and y and the z translation held at zero.
    Planar,
}

/// One `[[spatial]]` entry as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpatialSpec {
    /// Name, the stem of its CSV files (`spatial/NAME.csv`, with suffixes when expanded).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// The axis of the moment: `plantarflexion` (about −z), `inversion` (about +x for a right
    /// ankle) or `internal-rotation` (about +y for a right ankle).
    pub axis: Axis,
    /// First moment [N·m], positive in the axis's sense.
    pub from_nm: f64,
    /// Last moment \[N·m\].
    pub to_nm: f64,
    /// Moments, ends included (2 to 1 000 000).
    pub steps: usize,
    /// Prescribed plantarflexion angles \[deg\] (negative: dorsiflexion), one sweep each, α held
    /// there; empty: α is free.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plantarflexion_deg: Vec<f64>,
    /// Axial compression \[N\]: a force along +y on the TCS at its origin, pressing it into the TFS.
    #[serde(default)]
    pub axial_n: f64,
    /// The sectioning sequence: each item a set of ligaments cut (`[]` is intact), one sweep
    /// each; empty: intact only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sections: Vec<Vec<String>>,
    /// Free coordinates: `six` (the default) or `planar`.
    #[serde(default)]
    pub dof: Dof,
}

/// What one spatial sweep prescribes besides its moments: the axis, a held plantarflexion, an
/// axial compression, the ligaments cut and the free coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialOptions {
    /// The axis of the moments.
    pub axis: Axis,
    /// A prescribed plantarflexion \[deg\] (α held), or None (α free).
    pub plantarflexion_deg: Option<f64>,
    /// Axial compression \[N\], a force along +y on the TCS at its origin.
    pub axial_n: f64,
    /// The ligaments cut.
    pub cut: Vec<String>,
    /// The free coordinates.
    pub dof: Dof,
}

impl SpatialOptions {
    /// Checks the options against the atlas; `path` and `entry` name them in errors (the fields
    /// are named as in a `[[spatial]]` entry).
    pub fn validate(&self, path: &Path, entry: &str, atlas: &crate::geometry::atlas::Atlas) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Err(Error::invalid(path, entry, field, value, reason));
        if let Some(pf) = self.plantarflexion_deg {
            if !(pf.is_finite() && pf.abs() <= 60.0) {
                return bad("plantarflexion_deg", format!("{pf:?}"), "must be finite and within -60 .. 60 deg");
            }
        }
        if !(self.axial_n.is_finite() && (0.0..=MAX_AXIAL_N).contains(&self.axial_n)) {
            return bad("axial_n", format!("{:?}", self.axial_n), "a compression: finite, 0 .. 10000 N");
        }
        let names: Vec<&str> = atlas.ligaments.iter().map(|l| l.name.as_str()).collect();
        for (j, name) in self.cut.iter().enumerate() {
            if !names.contains(&name.as_str()) {
                let reason = format!("is not a ligament of the atlas ({})", names.join(", "));
                return bad(&format!("cut[{j}]"), format!("{name:?}"), &reason);
            }
            if self.cut[..j].contains(name) {
                return bad(&format!("cut[{j}]"), format!("{name:?}"), "is cut twice in this set");
            }
        }
        Ok(())
    }

    /// The sweep of `atlas` under `law` with these options at `moments_nm`, as the case `name`
    /// of the entry `entry`.
    pub fn sweep(
        &self,
        atlas: &crate::geometry::atlas::Atlas,
        law: crate::model::law::Law,
        moments_nm: Vec<f64>,
        solver: &SpatialSolver,
        (name, entry): (&str, &str),
    ) -> Result<SpatialCase> {
        let model = SpatialModel::new(atlas, law, &self.cut)?;
        let sweep = spatial_sweep(&model, &self.loading(moments_nm, atlas.is_left()), solver);
        Ok(SpatialCase {
            name: name.into(),
            entry: entry.into(),
            plantarflexion_deg: self.plantarflexion_deg,
            cut: self.cut.clone(),
            model,
            sweep,
        })
    }

    /// The loading of these options at `moments_nm`, on a right or left atlas.
    pub fn loading(&self, moments_nm: Vec<f64>, left: bool) -> SpatialLoading {
        let mut held: Held = if self.dof == Dof::Planar { PLANAR } else { FREE };
        let mut held_at = Chart::zeros();
        if let Some(pf) = self.plantarflexion_deg {
            held[ALPHA] = true;
            held_at[ALPHA] = -pf.to_radians();
        }
        SpatialLoading {
            axis: self.axis,
            moments_nm,
            force_n: Vector3::new(0.0, self.axial_n, 0.0),
            held,
            held_at,
            left,
        }
    }
}

/// One spatial sweep of `atlas` (under `law`) at the moments given [N·m, in the axis's sense]:
/// what `talus.spatial_sweep` runs. Err on options the atlas refuses or a moment that is not
/// finite or beyond ±10 000 N·m.
pub fn sweep_atlas(
    atlas: &crate::geometry::atlas::Atlas,
    law: crate::model::law::Law,
    options: &SpatialOptions,
    moments_nm: &[f64],
    solver: &SpatialSolver,
) -> Result<SpatialCase> {
    let path = Path::new("spatial_sweep");
    options.validate(path, "options", atlas)?;
    if moments_nm.is_empty() || moments_nm.len() > MAX_STEPS {
        return Err(Error::invalid(
            path,
            "options",
            "moments",
            format!("{} values", moments_nm.len()),
            "a sweep takes 1 to 1000000",
        ));
    }
    if let Some(i) = moments_nm.iter().position(|m| !(m.is_finite() && m.abs() <= MAX_MOMENT_NM)) {
        return Err(Error::invalid(
            path,
            "options",
            &format!("moments[{i}]"),
            format!("{:?}", moments_nm[i]),
            "must be finite and within -10000 .. 10000 N*m",
        ));
    }
    options.sweep(atlas, law, moments_nm.to_vec(), solver, ("spatial_sweep", "spatial_sweep"))
}

/// One sweep of an expanded `[[spatial]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialCase {
    /// The file stem: the entry's name, with `_pf<deg>` and `_<cut>` when expanded.
    pub name: String,
    /// The entry it comes from.
    pub entry: String,
    /// The prescribed plantarflexion \[deg\], if any.
    pub plantarflexion_deg: Option<f64>,
    /// The ligaments cut.
    pub cut: Vec<String>,
    /// The model swept.
    pub model: SpatialModel,
    /// Its points.
    pub sweep: SpatialSweep,
}

/// The label of a cut set: `intact`, or the names joined by `+`.
pub fn cut_label(cut: &[String]) -> String {
    if cut.is_empty() {
        "intact".into()
    } else {
        cut.join("+")
    }
}

const MAX_AXIAL_N: f64 = 1e4;

impl SpatialSpec {
    /// Checks the entry against the atlas; `entry` names it in errors.
    pub fn validate(&self, path: &Path, entry: &str, experiment: &Experiment) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Err(Error::invalid(path, entry, field, value, reason));
        let valid =
            !self.name.is_empty() && self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid {
            return bad("name", format!("{:?}", self.name), "names use letters, digits, '_' or '-'");
        }
        for (field, v) in [("from_nm", self.from_nm), ("to_nm", self.to_nm)] {
            if !(v.is_finite() && v.abs() <= MAX_MOMENT_NM) {
                return bad(field, format!("{v:?}"), "must be finite and within -10000 .. 10000 N*m");
            }
        }
        if self.from_nm >= self.to_nm {
            return bad("to_nm", self.to_nm.to_string(), "must exceed the first moment (from_nm)");
        }
        if !(2..=MAX_STEPS).contains(&self.steps) {
            return bad("steps", self.steps.to_string(), "must be between 2 and 1000000");
        }
        for (k, pf) in self.plantarflexion_deg.iter().enumerate() {
            if !(pf.is_finite() && pf.abs() <= 60.0) {
                return bad(
                    &format!("plantarflexion_deg[{k}]"),
                    format!("{pf:?}"),
                    "must be finite and within -60 .. 60 deg",
                );
            }
        }
        for (k, cut) in self.sections.iter().enumerate() {
            self.options(None, cut).validate(path, &format!("{entry} sections[{k}]"), &experiment.atlas)?;
        }
        self.options(None, &[]).validate(path, entry, &experiment.atlas)?;
        Ok(())
    }

    /// The sweeps this entry stands for: every prescribed angle (or none) with every cut set
    /// (or intact), angles first.
    fn cases(&self) -> Vec<(String, Option<f64>, Vec<String>)> {
        let angles: Vec<Option<f64>> = if self.plantarflexion_deg.is_empty() {
            vec![None]
        } else {
            self.plantarflexion_deg.iter().map(|&a| Some(a)).collect()
        };
        let cuts: Vec<Option<&Vec<String>>> =
            if self.sections.is_empty() { vec![None] } else { self.sections.iter().map(Some).collect() };
        let mut out = Vec::new();
        for a in &angles {
            for c in &cuts {
                let mut name = self.name.clone();
                if let Some(a) = a {
                    name.push_str(&format!("_pf{a}"));
                }
                if let Some(c) = c {
                    name.push_str(&format!("_{}", cut_label(c).replace('+', "-")));
                }
                out.push((name, *a, c.cloned().unwrap_or_default()));
            }
        }
        out
    }

    fn options(&self, plantarflexion_deg: Option<f64>, cut: &[String]) -> SpatialOptions {
        SpatialOptions { axis: self.axis, plantarflexion_deg, axial_n: self.axial_n, cut: cut.to_vec(), dof: self.dof }
    }
}

/// Every case's name is unique across the experiment (their CSVs share a folder).
pub fn validate_all(experiment: &Experiment) -> Result<()> {
    let mut names = std::collections::HashSet::new();
    for (i, s) in experiment.file.spatial.iter().enumerate() {
        let entry = format!("spatial[{i}] {:?}", s.name);
        s.validate(&experiment.path, &entry, experiment)?;
        for (name, _, _) in s.cases() {
            if !names.insert(name.clone()) || name == "summary" {
                return Err(Error::invalid(
                    &experiment.path,
                    &entry,
                    "name",
                    format!("{:?}", s.name),
                    &format!("its sweep {name:?} is named twice (or `summary`): choose another name"),
                ));
            }
        }
    }
    Ok(())
}

/// Runs every spatial sweep of the experiment on its atlas, under its law.
pub fn run_spatial(experiment: &Experiment, solver: &SpatialSolver) -> Result<Vec<SpatialCase>> {
    let mut out = Vec::new();
    for s in &experiment.file.spatial {
        for (name, pf, cut) in s.cases() {
            let moments = decimal_steps(s.from_nm, s.to_nm, s.steps);
            let case = s
                .options(pf, &cut)
                .sweep(&experiment.atlas, experiment.file.law, moments, solver, (&name, &s.name))
                .map_err(|e| e.within(format!("{}: spatial sweep {name:?}", experiment.path.display())))?;
            out.push(case);
        }
    }
    Ok(out)
}

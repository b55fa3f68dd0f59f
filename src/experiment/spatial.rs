//! The `[[spatial]]` entries of an experiment: sweeps of the atlas's 3D model in six degrees
//! of freedom ([`crate::spatial`]) along any load ([`super::load`]: moments about the
//! anatomical axes, drawer and other forces), each expanded over its prescribed plantarflexion
//! angles and its sectioning sequence, and what they show: ranges, laxity and load share per
//! cut, and how far the sagittal sweep leaves the plane against the planar model
//! (spatial/summary.json).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::load::{load_entry, LoadOptions, ResolvedLoad};
use super::Experiment;
use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::io::stamp::Layout;
use crate::model::law::Law;
use crate::spatial::equilibrium::{Held, SpatialSolver, FREE, PLANAR};
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::{Chart, ALPHA};
use crate::spatial::sweep::{spatial_sweep, SpatialLoading, SpatialSweep};

/// The layout of spatial/summary.json.
pub const LAYOUT: Layout = Layout { name: "spatial-summary", version: 2 };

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

load_entry! {
/// One `[[spatial]]` entry as written: its load (the fields of `super::load::LoadFields`; any [`super::load::Axis`] or
/// direction), the angles it holds, the ligaments it cuts, its free coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpatialSpec {
    /// Name, the stem of its CSV files (`spatial/NAME.csv`, with suffixes when expanded).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Values, ends included (2 to 1 000 000).
    pub steps: usize,
    /// Prescribed plantarflexion angles \[deg\] (negative: dorsiflexion), one sweep each, α held
    /// there; empty: α is free.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plantarflexion_deg: Vec<f64>,
    /// The sectioning sequence: each item a set of ligaments cut (`[]` is intact), one sweep
    /// each; empty: intact only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sections: Vec<Vec<String>>,
    /// Free coordinates: `six` (the default) or `planar`.
    #[serde(default)]
    pub dof: Dof,
}
}

/// What one spatial sweep prescribes besides its values: its load (direction, compression,
/// point), a held plantarflexion, the ligaments cut and the free coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpatialOptions {
    /// The load.
    pub load: LoadOptions,
    /// A prescribed plantarflexion \[deg\] (α held), or None (α free).
    pub plantarflexion_deg: Option<f64>,
    /// The ligaments cut.
    pub cut: Vec<String>,
    /// The free coordinates.
    pub dof: Dof,
}

impl SpatialOptions {
    /// Checks the options that are not the load against the atlas and `load` (a planar
    /// reduction takes only a load in the sagittal plane); `path` and `entry` name them in
    /// errors (the fields are named as in a `[[spatial]]` entry).
    pub fn validate(&self, path: &Path, entry: &str, atlas: &Atlas, load: &ResolvedLoad) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Err(Error::invalid(path, entry, field, value, reason));
        if let Some(pf) = self.plantarflexion_deg {
            if !(pf.is_finite() && pf.abs() <= 60.0) {
                return bad("plantarflexion_deg", format!("{pf:?}"), "must be finite and within -60 .. 60 deg");
            }
        }
        if self.dof == Dof::Planar && !load.direction.in_plane() {
            let reason = "leaves the sagittal plane, which dof = \"planar\" holds: it would sweep a held coordinate";
            return bad(self.load.field(), format!("{:?}", load.direction.name()), reason);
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

    /// The sweep of `atlas` under `law` with these options and `load`, as the case `name` of
    /// the entry `entry`.
    pub fn sweep(
        &self,
        atlas: &Atlas,
        law: Law,
        load: &ResolvedLoad,
        solver: &SpatialSolver,
        (name, entry): (&str, &str),
    ) -> Result<SpatialCase> {
        let model = SpatialModel::new(atlas, law, &self.cut)?;
        let sweep = spatial_sweep(&model, &self.loading(load), solver);
        Ok(SpatialCase {
            name: name.into(),
            entry: entry.into(),
            plantarflexion_deg: self.plantarflexion_deg,
            cut: self.cut.clone(),
            dof: self.dof,
            load: load.clone(),
            left: atlas.is_left(),
            model,
            sweep,
        })
    }

    /// The loading of these options along `load`.
    pub fn loading(&self, load: &ResolvedLoad) -> SpatialLoading {
        let mut held: Held = if self.dof == Dof::Planar { PLANAR } else { FREE };
        let mut held_at = Chart::zeros();
        if let Some(pf) = self.plantarflexion_deg {
            held[ALPHA] = true;
            held_at[ALPHA] = -pf.to_radians();
        }
        let (base, rate) = load.spatial();
        SpatialLoading { base, rate, values: load.values.clone(), held, held_at }
    }
}

/// One spatial sweep of `atlas` (under `law`) at the values given (N·m of a moment, N of a
/// force): what `talus.spatial_sweep` runs. Err on options the atlas refuses or a value that is
/// not finite or beyond ±10 000.
pub fn sweep_atlas(
    atlas: &Atlas,
    law: Law,
    options: &SpatialOptions,
    values: &[f64],
    solver: &SpatialSolver,
) -> Result<SpatialCase> {
    let path = Path::new("spatial_sweep");
    let bad = |field: &str, value: String, reason: &str| Error::invalid(path, "options", field, value, reason);
    if values.is_empty() || values.len() > crate::equilibrium::MAX_STEPS {
        let reason = format!("a sweep takes 1 to {}", crate::equilibrium::MAX_STEPS);
        return Err(bad("values", format!("{} values", values.len()), &reason));
    }
    let load = options.load.resolve(values, atlas, &bad)?;
    options.validate(path, "options", atlas, &load)?;
    options.sweep(atlas, law, &load, solver, ("spatial_sweep", "spatial_sweep"))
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
    /// The free coordinates.
    pub dof: Dof,
    /// The load swept.
    pub load: ResolvedLoad,
    /// A left atlas: inversion and internal rotation are mirrored.
    pub left: bool,
    /// The model swept.
    pub model: SpatialModel,
    /// Its points.
    pub sweep: SpatialSweep,
}

/// The label of a cut set: `intact`, or the names joined by `+`.
pub(crate) fn cut_label(cut: &[String]) -> String {
    if cut.is_empty() {
        "intact".into()
    } else {
        cut.join("+")
    }
}

/// The prescribed angles a spatial entry or study lists, refused when two are the same number
/// (0 and −0 included): they would be two names for one sweep.
fn check_distinct(path: &Path, entry: &str, field: &str, values: &[f64]) -> Result<()> {
    for (k, v) in values.iter().enumerate() {
        if let Some(j) = values[..k].iter().position(|w| w == v) {
            let reason = format!("is {field}[{j}] again ({}): each value names one sweep", values[j]);
            return Err(Error::invalid(path, entry, &format!("{field}[{k}]"), format!("{v:?}"), &reason));
        }
    }
    Ok(())
}

impl SpatialSpec {
    /// The entry's load on `atlas`, checked; `entry` names it in errors.
    pub(crate) fn resolved(&self, path: &Path, entry: &str, atlas: &Atlas) -> Result<ResolvedLoad> {
        self.load_fields().resolve(atlas, &|field, value, reason| Error::invalid(path, entry, field, value, reason))
    }

    /// Checks the entry against the atlas; `entry` names it in errors.
    pub fn validate(&self, path: &Path, entry: &str, experiment: &Experiment) -> Result<()> {
        let valid =
            !self.name.is_empty() && self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid {
            let reason = "names use letters, digits, '_' or '-'";
            return Err(Error::invalid(path, entry, "name", format!("{:?}", self.name), reason));
        }
        let load = self.resolved(path, entry, &experiment.atlas)?;
        for (k, pf) in self.plantarflexion_deg.iter().enumerate() {
            if !(pf.is_finite() && pf.abs() <= 60.0) {
                let reason = "must be finite and within -60 .. 60 deg";
                return Err(Error::invalid(
                    path,
                    entry,
                    &format!("plantarflexion_deg[{k}]"),
                    format!("{pf:?}"),
                    reason,
                ));
            }
        }
        check_distinct(path, entry, "plantarflexion_deg", &self.plantarflexion_deg)?;
        for (k, cut) in self.sections.iter().enumerate() {
            self.options(None, cut).validate(path, &format!("{entry} sections[{k}]"), &experiment.atlas, &load)?;
            // One set of ligaments is one sweep, in whatever order it is written.
            let same = |other: &Vec<String>| other.len() == cut.len() && cut.iter().all(|c| other.contains(c));
            if let Some(first) = self.sections[..k].iter().position(same) {
                let reason = format!("is sections[{first}] again (the same ligaments): each set names one sweep");
                return Err(Error::invalid(path, entry, &format!("sections[{k}]"), format!("{cut:?}"), &reason));
            }
        }
        self.options(None, &[]).validate(path, entry, &experiment.atlas, &load)
    }

    /// The sweeps this entry stands for: every prescribed angle (or none) with every cut set
    /// (or intact), angles first.
    pub fn cases(&self) -> Vec<(String, Option<f64>, Vec<String>)> {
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

    /// The options of one of its cases.
    pub fn options(&self, plantarflexion_deg: Option<f64>, cut: &[String]) -> SpatialOptions {
        SpatialOptions {
            load: LoadOptions {
                axis: self.axis,
                direction: self.direction,
                load: self.load,
                point_mm: self.point_mm,
                axial_n: self.axial_n,
            },
            plantarflexion_deg,
            cut: cut.to_vec(),
            dof: self.dof,
        }
    }
}

/// Every case's name is unique across the experiment (their CSVs share a folder, whose file
/// system may not tell upper from lower case).
pub(crate) fn validate_all(experiment: &Experiment) -> Result<()> {
    let mut names = std::collections::HashSet::new();
    for (i, s) in experiment.file.spatial.iter().enumerate() {
        let entry = format!("spatial[{i}] {:?}", s.name);
        s.validate(&experiment.path, &entry, experiment)?;
        for (name, _, _) in s.cases() {
            if !names.insert(name.to_lowercase()) || name.eq_ignore_ascii_case("summary") {
                return Err(Error::invalid(
                    &experiment.path,
                    &entry,
                    "name",
                    format!("{:?}", s.name),
                    &format!("its sweep {name:?} is named twice (or `summary`, in any case): choose another name"),
                ));
            }
        }
    }
    Ok(())
}

/// The spatial cases of an experiment that `wanted` keeps (by case name), run on `atlas` under
/// the experiment's law: every case for a run, only those its outputs read for a study's sample.
pub(crate) fn run_spatial_on(
    experiment: &Experiment,
    atlas: &Atlas,
    wanted: &dyn Fn(&str) -> bool,
    solver: &SpatialSolver,
) -> Result<Vec<SpatialCase>> {
    let mut out = Vec::new();
    for s in &experiment.file.spatial {
        let cases: Vec<_> = s.cases().into_iter().filter(|(name, _, _)| wanted(name)).collect();
        if cases.is_empty() {
            continue;
        }
        let load = s.resolved(&experiment.path, &format!("spatial {:?}", s.name), atlas)?;
        for (name, pf, cut) in cases {
            let case = s
                .options(pf, &cut)
                .sweep(atlas, experiment.file.law, &load, solver, (&name, &s.name))
                .map_err(|e| e.within(format!("{}: spatial sweep {name:?}", experiment.path.display())))?;
            out.push(case);
        }
    }
    Ok(out)
}

//! Experiment files (TOML, experiments/): an atlas, a calibration and a list of simulations,
//! each a moment sweep or an angle sweep, optionally on a modified atlas that is calibrated anew (the paper's
//! simulation #3 moves `PTT.tfs.y` by +1 mm).

pub mod load;
pub mod output;
pub mod perturbed;
pub mod plausibility;
pub mod reduction;
pub mod sensitivity;
pub mod spatial;
pub mod spatial_summary;
pub mod summary;
pub mod view;

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::calibration::fitted::FittedModel;
use crate::calibration::{calibrate_reusing, Bounds, Calibration, CalibrationSettings, Fixed, Tie};
use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::geometry::parameter::ParameterPath;
use crate::io::read_toml;
use crate::model::law::Law;
use crate::solver::driver::SolverSettings;
use crate::statics::equilibrium::EquilibriumSolver;
use crate::statics::model::PlanarLoad;
use crate::statics::model::PlanarModel;
use crate::statics::sweep::{angle_sweep_at, sweep_path, AngleSweepSpec, Census, Control, Sweep};
use crate::targets::PAPER_DISPLACEMENTS_MM;

/// One change to the atlas: `shift` adds to the value, `value` replaces it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Modification {
    /// The atlas number changed.
    pub parameter: ParameterPath,
    /// Added to the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<f64>,
    /// Replaces the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
}

load::load_entry! {
/// One sweep of the planar model: external loads along a sagittal `axis` (`plantarflexion`,
/// the default, with `from_nm`, `to_nm`; `anterior-drawer`, `posterior-drawer`, `distraction`
/// or `compression`, with `from_n`, `to_n`; or an in-plane `direction` with its `load`), or
/// prescribed angles (`control = "angle"`, with `from_deg`, `to_deg`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Name, used for its CSV file and in outputs (`sim1`).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Loads (moments or forces, by the load's kind; the default) or angles prescribed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<Control>,
    /// First prescribed angle \[deg\] (negative: dorsiflexion).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_deg: Option<f64>,
    /// Last prescribed angle \[deg\] (positive: plantarflexion).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_deg: Option<f64>,
    /// Loads (or angles), ends included.
    pub steps: usize,
    /// Load control only: count the equilibria of every load within ±`census_deg` of
    /// neutral (see [`Census`]), so that loads with others besides the followed one are named.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub census_deg: Option<f64>,
    /// Changes to the atlas for this simulation, calibrated anew.
    #[serde(default)]
    pub modify: Vec<Modification>,
}
}

/// What a simulation prescribes, validated.
#[derive(Clone, Debug, PartialEq)]
pub enum Loading {
    /// External loads along a path (moments or forces), at its values.
    Path(load::ResolvedLoad),
    /// Rotations prescribed, under a constant force (the load's compression at its point).
    Angle(AngleSweepSpec, load::ResolvedLoad),
}

impl Loading {
    /// Runs the sweep on a model.
    pub fn run(&self, model: &PlanarModel, solver: &EquilibriumSolver) -> Result<Sweep> {
        match self {
            Loading::Path(load) => sweep_path(model, &load.planar(), &load.values, solver),
            Loading::Angle(spec, load) => angle_sweep_at(model, &load.planar().base, &spec.angles_deg(), solver),
        }
    }

    /// The load (the swept one, or under angle control the constant one).
    pub fn load(&self) -> &load::ResolvedLoad {
        match self {
            Loading::Path(load) | Loading::Angle(_, load) => load,
        }
    }
}

/// A sweep of the planar model of a calibration of `atlas` at `values`: loads along `load`'s
/// direction, or with `angle` prescribed angles \[deg\] under its constant force; what
/// `talus.sweep` runs. Err on options the atlas refuses (named as a `[[simulation]]` names
/// them; the values as `values[i]`).
pub(crate) fn sweep_model(
    atlas: &Atlas,
    model: &PlanarModel,
    (load, angle): (&load::LoadOptions, bool),
    values: &[f64],
    solver: &EquilibriumSolver,
) -> Result<Sweep> {
    let path = Path::new("sweep");
    let bad = |field: &str, value: String, reason: &str| Error::invalid(path, "options", field, value, reason);
    if angle {
        if load.axis.is_some() || load.direction.is_some() {
            return Err(bad(load.field(), "given".into(), "not used with angles: the rotation is prescribed"));
        }
        let constant = load.resolve(&[], atlas, &bad)?;
        return angle_sweep_at(model, &constant.planar().base, values, solver);
    }
    let resolved = load.resolve(&[], atlas, &bad)?;
    if !resolved.direction.in_plane() {
        let reason = "leaves the sagittal plane: the planar model takes a moment about z or a force in x and y";
        return Err(bad(load.field(), format!("{:?}", resolved.direction.name()), reason));
    }
    sweep_path(model, &resolved.planar(), values, solver)
}

impl SimulationSpec {
    /// A sweep of `steps` values from `from` to `to`: of the load along `axis` (a moment [N·m]
    /// or a force \[N\] by its kind; plantarflexion moments without one), or with `angle` of the
    /// prescribed angle \[deg\].
    pub fn ranged(
        name: &str,
        axis: Option<load::Axis>,
        (from, to): (f64, f64),
        steps: usize,
        angle: bool,
    ) -> SimulationSpec {
        let mut spec = SimulationSpec::moment(name, from, to, steps);
        spec.axis = axis;
        if angle {
            (spec.control, spec.from_nm, spec.to_nm, spec.from_deg, spec.to_deg) =
                (Some(Control::Angle), None, None, Some(from), Some(to));
        } else if axis.is_some_and(|a| a.kind() == load::LoadKind::Force) {
            (spec.from_nm, spec.to_nm, spec.from_n, spec.to_n) = (None, None, Some(from), Some(to));
        }
        spec
    }

    /// A moment sweep from `from_nm` to `to_nm`.
    pub fn moment(name: &str, from_nm: f64, to_nm: f64, steps: usize) -> SimulationSpec {
        SimulationSpec {
            name: name.into(),
            description: String::new(),
            control: None,
            axis: None,
            direction: None,
            load: None,
            from_nm: Some(from_nm),
            to_nm: Some(to_nm),
            from_n: None,
            to_n: None,
            axial_n: 0.0,
            point_mm: None,
            from_deg: None,
            to_deg: None,
            steps,
            census_deg: None,
            modify: Vec::new(),
        }
    }

    /// Checks the simulation's range of values alone, before any file is read; `path` and
    /// `entry` name it in errors.
    pub(crate) fn check_range(&self, path: &Path, entry: &str) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Error::invalid(path, entry, field, value, reason);
        if self.control == Some(Control::Angle) {
            return self.angles(path, entry).map(|_| ());
        }
        self.load_fields().check_values(&bad).map(|_| ())
    }

    /// The prescribed angles of an angle-controlled simulation, checked.
    fn angles(&self, path: &Path, entry: &str) -> Result<AngleSweepSpec> {
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| Error::invalid(path, entry, field, "missing".into(), "required by this `control`"))
        };
        let spec = AngleSweepSpec {
            from_deg: need("from_deg", self.from_deg)?,
            to_deg: need("to_deg", self.to_deg)?,
            steps: self.steps,
        };
        spec.validate(&format!("{} {entry}", path.display()))?;
        Ok(spec)
    }

    /// The sweep this simulation prescribes on `atlas` (whose contacts place a force by
    /// default); `path` and `entry` name it in errors.
    pub fn loading(&self, path: &Path, entry: &str, atlas: &Atlas) -> Result<Loading> {
        let bad = |field: &str, value: String, reason: &str| Error::invalid(path, entry, field, value, reason);
        let refuse = |field: &str, v: Option<f64>, control: &str| match v {
            Some(v) => Err(bad(field, v.to_string(), &format!("not used with control = \"{control}\""))),
            None => Ok(()),
        };
        if self.control == Some(Control::Angle) {
            for (field, v) in
                [("from_nm", self.from_nm), ("to_nm", self.to_nm), ("from_n", self.from_n), ("to_n", self.to_n)]
            {
                refuse(field, v, "angle")?;
            }
            if let Some(c) = self.census_deg {
                return Err(bad(
                    "census_deg",
                    c.to_string(),
                    "a census is taken under load control, over 0 < census_deg <= 180",
                ));
            }
            if self.axis.is_some() || self.direction.is_some() || self.load.is_some() {
                return Err(bad(
                    "axis",
                    format!("{:?}", self.axis.map_or("direction", |a| a.name())),
                    "not used with control = \"angle\": the rotation is prescribed",
                ));
            }
            let spec = self.angles(path, entry)?;
            return Ok(Loading::Angle(spec, self.load_fields().resolve_with(&[], atlas, &bad)?));
        }
        refuse("from_deg", self.from_deg, "moment")?;
        refuse("to_deg", self.to_deg, "moment")?;
        let resolved = self.load_fields().resolve(atlas, &bad)?;
        if !resolved.direction.in_plane() {
            let field = if self.axis.is_some() { "axis" } else { "direction" };
            let reason = "leaves the sagittal plane: the planar model takes a moment about z or a force in x and y (a [[spatial]] entry takes any)";
            return Err(bad(field, format!("{:?}", resolved.direction.name()), reason));
        }
        let kind = match resolved.direction.kind {
            load::LoadKind::Moment => Control::Moment,
            load::LoadKind::Force => Control::Force,
        };
        if let Some(c) = self.control.filter(|c| *c != kind) {
            let reason =
                format!("{} is swept under {} control", resolved.direction.name(), format!("{kind:?}").to_lowercase());
            return Err(bad("control", format!("{:?}", format!("{c:?}").to_lowercase()), &reason));
        }
        if let Some(c) = self.census_deg {
            if !(c > 0.0 && c <= 180.0) {
                return Err(bad(
                    "census_deg",
                    c.to_string(),
                    "a census is taken under load control, over 0 < census_deg <= 180",
                ));
            }
        }
        Ok(Loading::Path(resolved))
    }
}

/// The `[calibration]` table: everything of [`CalibrationSettings`] but the law.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSection {
    /// The displacements of the 3D model \[mm\] (default: the paper's ±4 mm along x and y).
    #[serde(default = "paper_displacements", deserialize_with = "crate::geometry::atlas::points")]
    pub displacements_mm: Vec<[f64; 3]>,
    /// Solver and its tolerances.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Bounds of A and B.
    #[serde(default)]
    pub bounds: Bounds,
    /// Parameters held fixed.
    #[serde(default)]
    pub fixed: Vec<Fixed>,
    /// Parameters shared by ligaments.
    #[serde(default)]
    pub tied: Vec<Tie>,
}

fn paper_displacements() -> Vec<[f64; 3]> {
    PAPER_DISPLACEMENTS_MM.to_vec()
}

impl Default for CalibrationSection {
    fn default() -> Self {
        CalibrationSection {
            displacements_mm: paper_displacements(),
            solver: SolverSettings::default(),
            bounds: Bounds::default(),
            fixed: Vec::new(),
            tied: Vec::new(),
        }
    }
}

/// An experiment file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name, the default results folder.
    pub name: String,
    /// What it reproduces.
    #[serde(default)]
    pub description: String,
    /// Atlas path, relative to the experiment file.
    pub atlas: PathBuf,
    /// The ligament law.
    #[serde(default)]
    pub law: Law,
    /// How the atlas is calibrated.
    #[serde(default)]
    pub calibration: CalibrationSection,
    /// The planar sweeps.
    #[serde(rename = "simulation", default)]
    pub simulations: Vec<SimulationSpec>,
    /// The spatial sweeps, on the atlas's 3D model ([`spatial`]).
    #[serde(rename = "spatial", default, skip_serializing_if = "Vec::is_empty")]
    pub spatial: Vec<spatial::SpatialSpec>,
}

/// A loaded, validated experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The experiment file.
    pub path: PathBuf,
    /// Its contents.
    pub file: ExperimentFile,
    /// The atlas file it names.
    pub atlas_path: PathBuf,
    /// The atlas, validated.
    pub atlas: Atlas,
}

/// Why a simulation's name cannot be used: its SIM.csv would be another file of the run's
/// folder (fitted.csv, targets.csv, SIM_fitted.csv, SIM_targets.csv, measured.csv, or another
/// simulation's SIM_parent.csv). None where it can.
pub(crate) fn taken_file_name<'a>(name: &str, mut simulations: impl Iterator<Item = &'a str>) -> Option<String> {
    let table =
        ["fitted", "targets", "measured"].contains(&name) || name.ends_with("_fitted") || name.ends_with("_targets");
    if table {
        return Some(format!("{name}.csv would be one of the run's tables: choose another name"));
    }
    let parent = name.strip_suffix("_parent").filter(|sim| simulations.any(|s| s == *sim))?;
    Some(format!("{name}.csv would be simulation {parent:?}'s parent sweep ({parent}_parent.csv): choose another name"))
}

impl ExperimentFile {
    /// The experiment as its TOML file holds it (what `talus.Experiment.to_toml` returns).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("an experiment file always serialises to TOML")
    }
}

impl Experiment {
    /// Reads an experiment and its atlas; every simulation's sweep and modifications are checked.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Experiment> {
        let path = path.as_ref();
        Experiment::from_experiment_file(read_toml(path, "experiment TOML")?, path)
    }

    /// An experiment from its file's fields (built in memory, as Python's `talus.Experiment`
    /// is), checked as [`Experiment::from_file`] checks a file at `path`: its atlas is read
    /// relative to `path`'s folder, and errors name `path`.
    pub fn from_experiment_file(file: ExperimentFile, path: &Path) -> Result<Experiment> {
        let atlas_path = normalize(&path.parent().unwrap_or(Path::new(".")).join(&file.atlas));
        let atlas = Atlas::from_file(&atlas_path)?;
        let experiment = Experiment { path: path.to_path_buf(), file, atlas_path, atlas };
        experiment.validate()?;
        Ok(experiment)
    }

    fn validate(&self) -> Result<()> {
        let path = &self.path;
        let f = &self.file;
        if f.name.trim().is_empty() || f.name.contains(['/', '\\']) {
            return Err(Error::invalid(
                path,
                "experiment",
                "name",
                format!("{:?}", f.name),
                "needs a name usable as a folder",
            ));
        }
        self.calibration_settings().validate(&self.atlas, path)?;
        if f.simulations.is_empty() && f.spatial.is_empty() {
            return Err(Error::invalid(
                path,
                "experiment",
                "simulation",
                "[]".into(),
                "at least one [[simulation]] or [[spatial]] is required",
            ));
        }
        spatial::validate_all(self)?;
        let mut names = std::collections::HashSet::new();
        for (i, s) in f.simulations.iter().enumerate() {
            let entry = format!("simulation[{i}] {:?}", s.name);
            let valid = !s.name.is_empty() && s.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid || !names.insert(s.name.clone()) {
                return Err(Error::invalid(
                    path,
                    &entry,
                    "name",
                    format!("{:?}", s.name),
                    "names must be unique and use letters, digits, '_' or '-'",
                ));
            }
            if let Some(reason) = taken_file_name(&s.name, f.simulations.iter().map(|s| s.name.as_str())) {
                return Err(Error::invalid(path, &entry, "name", format!("{:?}", s.name), &reason));
            }
            s.loading(path, &entry, &self.modified_atlas(s)?)?;
        }
        Ok(())
    }

    /// The same experiment on another atlas (one edited in memory, read from `source`), checked
    /// as a file naming that atlas is: its calibration settings and every simulation's sweep and
    /// modifications.
    pub fn with_atlas(self, atlas: Atlas, source: &Path) -> Result<Experiment> {
        let experiment = Experiment { atlas, atlas_path: source.to_path_buf(), ..self };
        experiment.validate()?;
        Ok(experiment)
    }

    /// Every file the experiment reads: itself and its atlas.
    pub fn inputs(&self) -> Vec<PathBuf> {
        vec![self.path.clone(), self.atlas_path.clone()]
    }

    /// The calibration settings of this experiment.
    pub fn calibration_settings(&self) -> CalibrationSettings {
        let c = &self.file.calibration;
        CalibrationSettings {
            law: self.file.law,
            displacements_mm: c.displacements_mm.clone(),
            solver: c.solver,
            bounds: c.bounds,
            fixed: c.fixed.clone(),
            tied: c.tied.clone(),
        }
    }

    /// The atlas of one simulation, with its modifications applied and validated.
    pub fn modified_atlas(&self, sim: &SimulationSpec) -> Result<Atlas> {
        self.modified(&self.atlas, sim).map(Cow::into_owned)
    }

    /// `atlas` with a simulation's modifications applied and validated; borrowed as it is when
    /// the simulation modifies nothing.
    fn modified<'a>(&self, atlas: &'a Atlas, sim: &SimulationSpec) -> Result<Cow<'a, Atlas>> {
        if sim.modify.is_empty() {
            return Ok(Cow::Borrowed(atlas));
        }
        let mut atlas = atlas.clone();
        for (k, m) in sim.modify.iter().enumerate() {
            let entry = format!("simulation {:?} modify[{k}]", sim.name);
            let old = m.parameter.get(&atlas, &self.path)?;
            let new = match (m.shift, m.value) {
                (Some(d), None) if d.is_finite() => old + d,
                (None, Some(v)) if v.is_finite() => v,
                (Some(d), None) => {
                    return Err(Error::invalid(&self.path, &entry, "shift", d.to_string(), "must be finite"))
                }
                (None, Some(v)) => {
                    return Err(Error::invalid(&self.path, &entry, "value", v.to_string(), "must be finite"))
                }
                _ => {
                    return Err(Error::invalid(
                        &self.path,
                        &entry,
                        "shift",
                        format!(
                            "{} and value = {}",
                            m.shift.map_or("none".into(), |v| v.to_string()),
                            m.value.map_or("none".into(), |v| v.to_string())
                        ),
                        "give exactly one of `shift` or `value`",
                    ))
                }
            };
            m.parameter.set(&mut atlas, new, &self.path)?;
        }
        atlas.meta.name = format!("{} ({})", atlas.meta.name, describe(&sim.modify));
        atlas.validate(&self.path.with_file_name(format!("{} [simulation {}]", self.path.display(), sim.name)))?;
        Ok(Cow::Owned(atlas))
    }
}

/// `a/b/../c` as `a/c`, without touching the file system.
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            std::path::Component::ParentDir if out.file_name().is_some() && !out.ends_with("..") => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

fn describe(mods: &[Modification]) -> String {
    mods.iter()
        .map(|m| match (m.shift, m.value) {
            (Some(d), _) => format!("{} {:+}", m.parameter, d),
            (_, Some(v)) => format!("{} = {}", m.parameter, v),
            _ => m.parameter.to_string(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One calibrated atlas of an experiment.
#[derive(Clone, Debug)]
pub struct CalibratedAtlas {
    /// `base`, or the name of the simulation whose modifications made this atlas.
    pub label: String,
    /// Targets and per-ligament fits.
    pub calibration: Calibration,
    /// The same as a fitted model (fitted.json).
    pub fitted: FittedModel,
}

/// One simulation's outcome.
#[derive(Clone, Debug)]
pub struct SimulationResult {
    /// The simulation as written.
    pub spec: SimulationSpec,
    /// Index into [`ExperimentResult::calibrations`].
    pub calibration: usize,
    /// Its load, resolved on its atlas (the swept one, or the constant one under angle control).
    pub load: load::ResolvedLoad,
    /// The planar model swept.
    pub model: PlanarModel,
    /// The sweep's points.
    pub sweep: Sweep,
}

/// Everything an experiment produced.
#[derive(Clone, Debug)]
pub struct ExperimentResult {
    /// One per distinct atlas, in the order the simulations first need them (`base`, the
    /// unmodified atlas's, is first unless the first simulation modifies the atlas).
    pub calibrations: Vec<CalibratedAtlas>,
    /// One per simulation, in file order.
    pub simulations: Vec<SimulationResult>,
    /// The spatial sweeps run, expanded, in file order (all of them for `talus run`; those its
    /// outputs read for a study's sample).
    pub spatial: Vec<spatial::SpatialCase>,
}

impl ExperimentResult {
    /// The calibration of the unmodified atlas, if a simulation uses it.
    pub fn base(&self) -> Option<&CalibratedAtlas> {
        self.calibrations.iter().find(|c| c.label == "base")
    }

    /// Every sweep of the run, planar then spatial, as the one view outputs, summaries and
    /// failure reports read.
    pub fn sweeps(&self) -> impl Iterator<Item = &dyn view::SweepView> {
        let planar = self.simulations.iter().map(|s| s as &dyn view::SweepView);
        planar.chain(self.spatial.iter().map(|c| c as &dyn view::SweepView))
    }

    /// The sweep of this name: a simulation's (`sim2`), or a spatial case's (`spatial.NAME`).
    pub fn sweep(&self, name: &view::SweepName) -> Option<&dyn view::SweepView> {
        match name {
            view::SweepName::Planar(n) => {
                self.simulations.iter().find(|s| s.spec.name == *n).map(|s| s as &dyn view::SweepView)
            }
            view::SweepName::Spatial(n) => {
                self.spatial.iter().find(|c| c.name == *n).map(|c| c as &dyn view::SweepView)
            }
        }
    }

    /// Every (sweep, prescribed value, reason) whose equilibrium was not accepted, planar then
    /// spatial.
    pub fn failures(&self) -> Vec<view::StepFailure> {
        self.sweeps().flat_map(view::failures).collect()
    }
}

/// Calibrates each distinct atlas once, then runs every sweep, planar and spatial. A fit that
/// cannot be used (not converged, non-physical) is an error naming the ligament.
pub fn run_experiment(experiment: &Experiment, solver: &EquilibriumSolver) -> Result<ExperimentResult> {
    run_on(experiment, &experiment.atlas, Censuses::AsWritten, Cases::All, solver)
}

/// Which spatial cases a run computes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Cases<'a> {
    /// Every one (`talus run`).
    All,
    /// Those named (a study's sample: the cases its outputs read).
    Only(&'a [String]),
}

/// Whether a run takes the censuses its simulations ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Censuses {
    /// As the file says.
    AsWritten,
    /// None: the run is read at outputs, which never read a census (it only names loads with
    /// other equilibria, and costs more than the sweeps it accompanies).
    Skipped,
}

/// [`run_experiment`] on `atlas` in place of the experiment's own (validated by the caller):
/// a study's or an identification's perturbed atlas, without a copy of the experiment.
pub(crate) fn run_on(
    experiment: &Experiment,
    atlas: &Atlas,
    censuses: Censuses,
    cases: Cases,
    solver: &EquilibriumSolver,
) -> Result<ExperimentResult> {
    let settings = experiment.calibration_settings();
    let mut calibrations: Vec<CalibratedAtlas> = Vec::new();
    let mut simulations = Vec::new();
    let mut taken: Vec<(usize, f64, PlanarLoad, Census)> = Vec::new();
    for sim in &experiment.file.simulations {
        let atlas = experiment.modified(atlas, sim)?;
        let index = match calibrations.iter().position(|c| *c.fitted.atlas() == *atlas) {
            Some(i) => i,
            None => {
                let previous: Vec<(&Atlas, &Calibration)> =
                    calibrations.iter().map(|c| (c.fitted.atlas(), &c.calibration)).collect();
                let calibration = calibrate_reusing(&atlas, &settings, &previous)?;
                let label = if sim.modify.is_empty() { "base".to_string() } else { sim.name.clone() };
                let fitted = FittedModel::with_atlas(atlas.into_owned(), &settings, &calibration).map_err(|e| {
                    e.within(format!("{}: calibration for simulation {}", experiment.path.display(), sim.name))
                })?;
                calibrations.push(CalibratedAtlas { label, calibration, fitted });
                calibrations.len() - 1
            }
        };
        let model = PlanarModel::from_fitted(&calibrations[index].fitted)?;
        let entry = format!("simulation {:?}", sim.name);
        let loading = sim.loading(&experiment.path, &entry, calibrations[index].fitted.atlas())?;
        let mut result = loading.run(&model, solver)?;
        let mut spec = sim.clone();
        match (censuses, sim.census_deg, &loading) {
            (Censuses::AsWritten, Some(half_range), Loading::Path(load)) if result.control == Control::Force => {
                // A force moves M(θ): one census per load.
                Census::count_along(&model, &load.planar(), half_range, &mut result)?;
            }
            (Censuses::AsWritten, Some(half_range), Loading::Path(load)) => {
                // One census per calibrated model, range and constant force (the paper's #1 and
                // #2 share one).
                let base = load.planar().base;
                let known = taken.iter().position(|(i, h, b, _)| *i == index && *h == half_range && *b == base);
                let k = match known {
                    Some(k) => k,
                    None => {
                        taken.push((index, half_range, base, Census::of(&model, &base, half_range)?));
                        taken.len() - 1
                    }
                };
                taken[k].3.count(&mut result);
            }
            (Censuses::Skipped, _, _) => spec.census_deg = None,
            _ => {}
        }
        simulations.push(SimulationResult {
            spec,
            calibration: index,
            load: loading.load().clone(),
            model,
            sweep: result,
        });
    }
    let spatial_solver = crate::spatial::equilibrium::SpatialSolver::new();
    let spatial = match cases {
        Cases::All => spatial::run_spatial_on(experiment, atlas, &|_| true, &spatial_solver)?,
        Cases::Only(names) => {
            spatial::run_spatial_on(experiment, atlas, &|n| names.iter().any(|m| m == n), &spatial_solver)?
        }
    };
    Ok(ExperimentResult { calibrations, simulations, spatial })
}

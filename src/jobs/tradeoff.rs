//! `talus tradeoff`: an identification with anatomical priors run at each of their weights, its
//! atlases scored against the paper and the anatomy beside reference atlases, written as
//! tradeoff.csv, tradeoff.json, one atlas per weight and the Pareto figure.

use std::path::{Path, PathBuf};

use super::Folder;
use crate::error::{Error, Result};
use crate::experiment::run_experiment;
use crate::geometry::atlas::Atlas;
use crate::identify::tradeoff::{choose, mark_pareto, TradeoffPoint};
use crate::identify::{identify, Identification};
use crate::io::table::{Table, Values};
use crate::io::write_atomic;
use crate::report::markdown::{headline_within, rms_relative};
use crate::statics::equilibrium::EquilibriumSolver;

/// The largest |z| the chosen atlas may have (every length and change within 2 SD).
pub const MAX_Z: f64 = 2.0;

/// An atlas run through `id`'s experiment and scored: against the paper's values (where the
/// experiment has its simulations), the identification's targets and its `[anatomy]` priors.
pub(crate) fn score(id: &Identification, label: &str, weight: Option<f64>, atlas: &Atlas) -> Result<TradeoffPoint> {
    let mut experiment = id.problem.experiment().clone();
    experiment.atlas = atlas.clone();
    let result = run_experiment(&experiment, &EquilibriumSolver::new())?;
    let summary = crate::experiment::summary::summary(&experiment, &result);
    let (worst_abs_z, signs_as_in_vivo) = id.problem.anatomy_scores(atlas, &result)?;
    let (rms, reported) = rms_relative(&summary);
    Ok(TradeoffPoint {
        label: label.to_string(),
        weight,
        converged: true,
        headline_within_5pct: (reported > 0).then(|| headline_within(&summary, 0.05)),
        rms_relative: (reported > 0).then_some(rms),
        targets_rms_relative: id.problem.targets_rms_relative(atlas, &result)?,
        worst_abs_z,
        signs_as_in_vivo,
        pareto: false,
    })
}

/// The identification at each of `weights`, then each of `references`, scored; the identified
/// atlases in the order of `weights`. A weight whose identification fails is an error naming it.
pub fn sweep(
    id: &Identification,
    weights: &[f64],
    references: &[(String, Atlas)],
) -> Result<(Vec<TradeoffPoint>, Vec<Atlas>)> {
    let mut points = Vec::new();
    let mut atlases = Vec::new();
    for &w in weights {
        let at = id.with_anatomy_weight(w)?;
        let (report, atlas) =
            identify(&at).map_err(|e| e.within(format!("the identification at anatomy weight {w}")))?;
        let mut point = score(&at, &format!("weight {w}"), Some(w), &atlas)?;
        point.converged = report.termination.converged;
        points.push(point);
        atlases.push(atlas);
    }
    for (name, atlas) in references {
        points.push(score(id, name, None, atlas)?);
    }
    mark_pareto(&mut points);
    Ok((points, atlases))
}

/// The points as tradeoff.csv's table, one row each, with the chosen one marked.
fn tradeoff_table(points: &[TradeoffPoint], chosen: Option<usize>) -> Table {
    let column = |f: &dyn Fn(&TradeoffPoint) -> f64| Values::Float(points.iter().map(f).collect());
    let flag = |f: &dyn Fn(usize, &TradeoffPoint) -> bool| {
        Values::Bool(points.iter().enumerate().map(|(i, p)| Some(f(i, p))).collect())
    };
    let mut t = Table::default();
    t.push("label", Values::Text(points.iter().map(|p| p.label.clone().into()).collect()));
    t.push("weight", Values::OptFloat(points.iter().map(|p| p.weight).collect()));
    t.push("converged", flag(&|_, p| p.converged));
    t.push(
        "headline_within_5pct",
        Values::Count(points.iter().map(|p| p.headline_within_5pct.map(|n| n as u64)).collect()),
    );
    t.push("rms_relative", Values::OptFloat(points.iter().map(|p| p.rms_relative).collect()));
    t.push("targets_rms_relative", column(&|p| p.targets_rms_relative));
    t.push("worst_abs_z", column(&|p| p.worst_abs_z));
    t.push("signs_as_in_vivo", Values::Bool(points.iter().map(|p| p.signs_as_in_vivo).collect()));
    t.push("pareto", flag(&|_, p| p.pareto));
    t.push("chosen", flag(&|i, _| Some(i) == chosen));
    t
}

/// What a trade-off found and wrote.
#[derive(Debug)]
pub struct TradeoffOutcome {
    /// Every point: the weights', then the references'.
    pub points: Vec<TradeoffPoint>,
    /// The chosen point ([`choose`] with [`MAX_Z`]), if any qualifies.
    pub chosen: Option<usize>,
    /// The atlas identified at each weight, in the folder.
    pub atlases: Vec<PathBuf>,
}

impl TradeoffOutcome {
    /// The points as a Markdown table, the chosen one in bold.
    pub fn report(&self) -> String {
        let mut t = String::from(
            "| atlas | converged | headline within 5 % | RMS over the reported values | RMS over the targets | worst abs z | signs as in vivo | Pareto |\n|---|---|---|---|---|---|---|---|\n",
        );
        for (i, p) in self.points.iter().enumerate() {
            let bold = if Some(i) == self.chosen { "**" } else { "" };
            t.push_str(&format!(
                "| {bold}{}{bold} | {} | {} | {} | {:.2} % | {:.2} | {} | {} |\n",
                p.label,
                if p.converged { "yes" } else { "no" },
                p.headline_within_5pct.map_or("-".into(), |n| format!("{n} of 12")),
                p.rms_relative.map_or("-".into(), |r| format!("{:.2} %", 100.0 * r)),
                100.0 * p.targets_rms_relative,
                p.worst_abs_z,
                p.signs_as_in_vivo.map_or("-", |s| if s { "yes" } else { "no" }),
                if p.pareto { "yes" } else { "" },
            ));
        }
        t
    }
}

/// At least one weight, each named once by value (0.1 and 0.10 would write one atlas file twice),
/// checked before the folder is touched; each weight's own range is checked by the
/// identification.
fn check_weights(weights: &[f64]) -> Result<()> {
    if weights.is_empty() {
        return Err(Error::argument("tradeoff", "weights", "[]", "give at least one anatomy weight"));
    }
    for (k, w) in weights.iter().enumerate() {
        if let Some(j) = weights[..k].iter().position(|v| v == w) {
            return Err(Error::Argument {
                job: "tradeoff",
                option: "weights",
                index: Some(k),
                value: w.to_string(),
                reason: format!("is weights[{j}] again: each weight names one atlas file (atlas_w{w}.toml)"),
            });
        }
    }
    Ok(())
}

/// Runs `id` (read from `main`) at each of `weights` and scores its atlases beside the
/// `references` (name, atlas file), writing into `folder`: tradeoff.json and tradeoff.csv, each
/// weight's identified atlas as `atlas_wW.toml`, and with `figures` pareto.svg and pareto.png.
pub fn tradeoff(
    id: &Identification,
    main: &Path,
    weights: &[f64],
    references: &[PathBuf],
    folder: &Folder,
    figures: bool,
) -> Result<TradeoffOutcome> {
    check_weights(weights)?;
    let mut inputs = id.inputs();
    inputs.extend(references.iter().cloned());
    let job = folder.open("tradeoff", main, inputs)?;
    let refs = references
        .iter()
        .map(|p| {
            Ok((
                p.file_stem().map_or(p.display().to_string(), |s| s.to_string_lossy().into_owned()),
                Atlas::from_file(p)?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let (points, identified) = sweep(id, weights, &refs)?;
    let chosen = choose(&points, MAX_Z);
    let mut atlases = Vec::new();
    for (w, atlas) in weights.iter().zip(&identified) {
        let path = folder.out.join(format!("atlas_w{w}.toml"));
        write_atomic(&path, atlas.to_toml_string().as_bytes())?;
        atlases.push(path);
    }
    crate::io::write_json(&folder.out.join("tradeoff.json"), &points)?;
    write_atomic(&folder.out.join("tradeoff.csv"), &tradeoff_table(&points, chosen).to_csv())?;
    #[cfg(feature = "plots")]
    if figures {
        crate::report::figures::draw_tradeoff(&folder.out, &points, chosen)?;
    }
    #[cfg(not(feature = "plots"))]
    let _ = figures;
    job.finish()?;
    Ok(TradeoffOutcome { points, chosen, atlases })
}

//! Identification of attachment geometry from target outcomes (`talus identify`): an outer
//! least-squares fit over named atlas parameters, each bounded around the atlas, whose inner
//! loop is the whole pipeline (3D targets, calibration, sweeps); scalar and curve targets, an
//! optional prior toward the atlas, multi-start, and the identifiability of the result.

pub mod profile;
pub mod tradeoff;

mod file;
mod problem;
mod report;

pub use file::*;
pub(crate) use problem::*;
pub use report::*;

use std::path::Path;
use std::time::Instant;

use argmin::core::Jacobian;
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::solver::driver::{fit, MultiStart, SolverKind, SolverSettings, Termination};
use crate::solver::parameters::{ParamSpec, Parameterization};
use crate::solver::statistics::Sigma;
use crate::solver::svd::{svd, Svd};

/// The identified atlas's file name in the output folder.
pub(crate) const IDENTIFIED_ATLAS: &str = "identified_atlas.toml";

/// Runs an identification and writes the identified atlas with its provenance.
pub fn identify(id: &Identification) -> Result<(IdentifyReport, Atlas)> {
    let start = Instant::now();
    let p = &id.problem;
    let specs = p
        .parameters
        .iter()
        .zip(&id.bounds)
        .map(|(name, b)| ParamSpec::free(name.to_string(), 0.0).bounded(-b, *b))
        .collect();
    let params = Parameterization::new(specs)?;
    let (at_atlas, start_residuals) = p.check_start(&id.path)?;
    let objective_start = half_sum_of_squares(&start_residuals);
    let outcome = fit(p.clone(), &params, &outer_settings(&id.file), None, Sigma::Relative)?;
    let x = &outcome.params;
    let identified = p.outputs(x).map_err(|e| e.within("the pipeline on the identified atlas"))?;
    let jac = p
        .jacobian(&DVector::from_column_slice(x))
        .map_err(|e| Error::solver("sensitivities at the identified atlas", e))?;
    let names: Vec<String> = p.parameters.iter().map(|q| q.to_string()).collect();
    let identifiability = identifiability(&jac, p.terms.len(), &names);
    let laplace = profile::Laplace::of(&jac);
    let (mut atlas, parameters) = shifted_atlas(id, x, laplace.as_ref())?;
    let (targets, constraints, anatomy) = outcomes(p, &at_atlas, &identified);
    let rms_relative_identified = rms(targets.iter().map(|t| t.identified_relative_difference));
    let rms_relative_atlas =
        targets.iter().map(|t| t.atlas_relative_difference).collect::<Option<Vec<f64>>>().map(|v| rms(v.into_iter()));
    let objective_end = half_sum_of_squares(outcome.residuals.as_slice());
    let profiles = profiles_at(id, x, objective_end, laplace.as_ref(), &names)?;
    let seconds = start.elapsed().as_secs_f64();
    let converged = outcome.termination.converged;
    let copied_to = id.copy_path().filter(|_| converged);
    record_provenance(&mut atlas, id, (objective_start, objective_end), &outcome.termination)?;
    let report = IdentifyReport {
        stamp: LAYOUT.stamp(),
        name: id.file.name.clone(),
        experiment: p.experiment.path.display().to_string(),
        parameters,
        targets,
        constraints,
        anatomy,
        objective_start,
        objective_end,
        rms_relative_atlas,
        rms_relative_identified,
        identifiability,
        posterior_covariance: laplace
            .as_ref()
            .map(|l| (0..l.covariance.nrows()).map(|i| l.covariance.row(i).iter().copied().collect()).collect()),
        profiles,
        termination: outcome.termination,
        sensitivities: (id.file.solver != SolverKind::NelderMead).then_some(id.file.sensitivities),
        iterations: outcome.iterations,
        evaluations: outcome.evaluations,
        pipeline_runs: p.pipeline_runs(),
        starts: id.file.starts,
        seconds,
        atlas_file: converged.then(|| IDENTIFIED_ATLAS.to_string()),
        copied_to: copied_to.map(|p| p.display().to_string()),
    };
    Ok((report, atlas))
}

/// The objective of the outer fit, ½ Σ r².
fn half_sum_of_squares(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// The outer solver as the file sets it: tight tolerances, its iterations and starts.
fn outer_settings(file: &IdentifyFile) -> SolverSettings {
    SolverSettings {
        kind: file.solver,
        ftol: 1e-10,
        xtol: 1e-10,
        max_evaluations: 100_000,
        max_iterations: file.max_iterations,
        multistart: (file.starts > 1).then_some(MultiStart { starts: file.starts, seed: file.seed }),
        separable: false,
    }
}

/// The profiles the identification asks for, along the posterior's least determined
/// directions from the identified shifts `x`; an error if it asks for some without a posterior.
fn profiles_at(
    id: &Identification,
    x: &[f64],
    objective_end: f64,
    laplace: Option<&profile::Laplace>,
    names: &[String],
) -> Result<Vec<profile::Profile>> {
    let p = &id.problem;
    Ok(match (laplace, id.file.profiles) {
        (_, 0) => Vec::new(),
        (Some(l), count) => {
            profile::profiles(p, x, objective_end, l, names, (count, id.file.profile_points, id.file.profile_span))?
        }
        (None, _) => {
            return Err(Error::invalid(
                &id.path,
                "identification",
                "profiles",
                id.file.profiles.to_string(),
                "profiles need a posterior, and the targets and priors leave a direction undetermined: give the \
                 parameters a prior_sigma",
            ))
        }
    })
}

/// The singular values of the targets' rows of the sensitivities (`targets` of them, priors and
/// constraints below) and the combinations they leave undetermined (below 1e-3 of the largest,
/// and the null space when there are fewer targets than parameters), by their four largest
/// components.
fn identifiability(jac: &DMatrix<f64>, targets: usize, names: &[String]) -> Identifiability {
    let data = jac.rows(0, targets).into_owned();
    let Svd { s: sv, v, .. } = svd(&data);
    let top = |row: DVector<f64>| {
        let mut comps: Vec<(String, f64)> = names.iter().cloned().zip(row.iter().copied()).collect();
        comps.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        comps.truncate(4);
        comps
    };
    let smax = sv.get(0).copied().unwrap_or(0.0);
    let mut undetermined: Vec<Vec<(String, f64)>> =
        (0..sv.len()).filter(|&i| sv[i] <= 1e-3 * smax).map(|i| top(v.column(i).into_owned())).collect();
    let null = names.len().saturating_sub(targets);
    if null > 0 {
        let what = format!("{null} combinations beyond the {targets} targets (the null space of the sensitivities)");
        undetermined.insert(0, vec![(what, f64::NAN)]);
    }
    Identifiability { singular_values: sv.iter().copied().collect(), undetermined }
}

/// The atlas moved by the shifts `x`, and each parameter before and after, with its
/// posterior sd where the Laplace posterior exists.
fn shifted_atlas(
    id: &Identification,
    x: &[f64],
    laplace: Option<&profile::Laplace>,
) -> Result<(Atlas, Vec<IdentifiedParameter>)> {
    let p = &id.problem;
    let posterior: Option<Vec<f64>> =
        laplace.map(|l| (0..l.covariance.nrows()).map(|i| l.covariance[(i, i)].sqrt()).collect());
    let mut atlas = p.experiment.atlas.clone();
    let mut parameters = Vec::new();
    for (k, ((name, shift), bound)) in p.parameters.iter().zip(x).zip(&id.bounds).enumerate() {
        let before = name.get(&atlas, &id.path)?;
        name.set(&mut atlas, before + shift, &id.path)?;
        parameters.push(IdentifiedParameter {
            name: name.to_string(),
            atlas: before,
            identified: before + shift,
            shift: *shift,
            bound: *bound,
            at_bound: (shift.abs() - bound).abs() <= 1e-6 * bound,
            posterior_sd: posterior.as_ref().map(|sd| sd[k]),
        });
    }
    Ok((atlas, parameters))
}

/// Each target, constraint and anatomical prior at the atlas (`at_atlas`) and at the identified atlas (`identified`: the outputs in [`IdentifyProblem::read`]'s order).
fn outcomes(
    p: &IdentifyProblem,
    at_atlas: &[f64],
    identified: &[f64],
) -> (Vec<TargetOutcome>, Vec<ConstraintOutcome>, Vec<AnatomyOutcome>) {
    let rel = relative;
    let targets = p
        .terms
        .iter()
        .enumerate()
        .map(|(i, t)| TargetOutcome {
            output: t.output.to_string(),
            target: t.value,
            atlas: Some(at_atlas[i]),
            identified: identified[i],
            atlas_relative_difference: Some(rel(at_atlas[i], t.value)),
            identified_relative_difference: rel(identified[i], t.value),
        })
        .collect();
    let n = p.terms.len();
    let finite = |v: f64| Some(v).filter(|v| v.is_finite());
    let constraints = p
        .limits
        .iter()
        .enumerate()
        .map(|(j, l)| ConstraintOutcome {
            output: l.output.to_string(),
            min: finite(l.min),
            max: finite(l.max),
            atlas: Some(at_atlas[n + j]),
            identified: identified[n + j],
            satisfied: l.min <= identified[n + j] && identified[n + j] <= l.max,
        })
        .collect();
    let n = n + p.limits.len();
    let anatomy = p
        .anatomy
        .iter()
        .enumerate()
        .map(|(j, t)| AnatomyOutcome {
            output: t.output.to_string(),
            mean: t.value,
            sd: t.scale,
            atlas: Some(at_atlas[n + j]),
            identified: identified[n + j],
            z: (identified[n + j] - t.value) / t.scale,
        })
        .collect();
    (targets, constraints, anatomy)
}

/// Names the identified atlas (after the file it is copied to, if any, else after its origin)
/// and records in its `source` how it was identified; then checks it.
fn record_provenance(
    atlas: &mut Atlas,
    id: &Identification,
    (objective_start, objective_end): (f64, f64),
    termination: &Termination,
) -> Result<()> {
    let p = &id.problem;
    atlas.meta.name = match id.file.write_atlas.as_ref().and_then(|w| w.file_stem()) {
        Some(stem) => stem.to_string_lossy().into_owned(),
        None => format!("{}-identified", p.experiment.atlas.meta.name),
    };
    atlas.meta.source = format!(
        "Identified by `talus identify {}` ({}) on {} from the atlas {}: {} parameters within their bounds, objective \
         0.5 sum r^2 {:.6e} -> {:.6e}, {} ({}). Original source: {}",
        id.path.display(),
        id.file.description,
        today(),
        p.experiment.atlas_path.display(),
        p.parameters.len(),
        objective_start,
        objective_end,
        termination.text,
        termination.code,
        p.experiment.atlas.meta.source
    );
    // The start atlas's promotion is not this one's: only `talus promote` records one.
    atlas.meta.promoted = None;
    atlas.validate(Path::new(IDENTIFIED_ATLAS))
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock.
fn today() -> String {
    let days =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

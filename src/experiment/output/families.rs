//! The families' table ([`FAMILIES`]) and how each reads its value from a run: peaks, ranges,
//! means, values interpolated at a point of a sweep, length changes, the atlas's numbers.

use super::{Args, Family, Missing, Models, Named, Reader, Tail};
use crate::experiment::summary::LigamentSummary;
use crate::experiment::summary::SimulationSummary;
use crate::experiment::view::Quantity;
use crate::experiment::view::{argmax, bracket, Bracket, SweepName, SweepView, Unread};
use crate::solver::tangent::Tangent;
use crate::statics::sweep::Control;

/// Degrees of an angle, read at a step.
fn angle(i: usize) -> Quantity {
    Quantity::Angle(i)
}

pub(super) fn sweep_of(a: &Args) -> &SweepName {
    a.sweep.as_ref().expect("a sweep family's arguments name its sweep")
}

fn ligament_of(a: &Args, view: &dyn SweepView) -> Result<usize, Missing> {
    let name = a.ligament.as_deref().unwrap_or("");
    view.ligament(name).ok_or_else(|| Missing::Absent(format!("{} has no ligament {name} (cut?)", sweep_of(a))))
}

fn view_of<'r>(a: &Args, r: &'r dyn Reader) -> Result<&'r dyn SweepView, Missing> {
    r.view(sweep_of(a)).ok_or_else(|| Missing::Absent(format!("the run has no sweep {}", sweep_of(a))))
}

/// Every step of a sweep, refused unless all were accepted and none is unstable (a peak or a
/// mean over the others would be biased, or read an equilibrium no joint holds).
fn whole(a: &Args, view: &dyn SweepView) -> Result<std::ops::Range<usize>, Missing> {
    if let Some(k) = (0..view.len()).find(|&k| !view.accepted(k) || view.unstable(k)) {
        let why = if view.accepted(k) { "is unstable" } else { "was not accepted" };
        return Err(Missing::Steps(format!(
            "{}: the step at {} {} {why}",
            sweep_of(a),
            view.prescribed(k),
            view.unit()
        )));
    }
    Ok(0..view.len())
}

/// The largest of a quantity over `steps` (the first of equals), with its derivatives; `floor`
/// without any step above it.
fn peak(
    a: &Args,
    r: &dyn Reader,
    view: &dyn SweepView,
    steps: impl Iterator<Item = usize>,
    floor: Option<f64>,
    q: Quantity,
) -> Result<Tangent, Missing> {
    match (argmax(view, steps, q), floor) {
        (Some((_, v)), Some(f)) if v <= f => Ok(Tangent::constant(f, r.n())),
        (Some((k, _)), _) => r.step(sweep_of(a), k, q),
        (None, Some(f)) => Ok(Tangent::constant(f, r.n())),
        (None, None) => Err(Missing::Steps(format!("{} has no step", sweep_of(a)))),
    }
}

/// The steps on one side of neutral (plantarflexion: positive values; dorsiflexion: negative).
fn side(view: &dyn SweepView, steps: std::ops::Range<usize>, plantar: bool) -> impl Iterator<Item = usize> + '_ {
    steps.filter(move |&k| (view.prescribed(k) > 0.0) == plantar && view.prescribed(k) != 0.0)
}

/// A quantity at the point of an `…_at` output, interpolated between the bracketing steps.
fn interpolated(a: &Args, r: &dyn Reader, q: Quantity) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let x = a.at.unwrap_or(f64::NAN);
    let found = bracket(view, x);
    interpolate(a, r, q, found)
}

/// `q` between the steps `found` brackets x with: the value as [`Bracket::lerp`] gives it, the
/// derivatives with the bracket's weight (its keys being prescribed, they do not move).
fn interpolate(a: &Args, r: &dyn Reader, q: Quantity, found: Result<Bracket, Unread>) -> Result<Tangent, Missing> {
    let x = a.at.unwrap_or(f64::NAN);
    let b = found.map_err(|why| match why {
        Unread::Outside => Missing::Absent(format!("{x} lies outside the values of {}", sweep_of(a))),
        other => Missing::Steps(format!("{} at {x}: {other}", sweep_of(a))),
    })?;
    let v0 = r.step(sweep_of(a), b.steps[0], q)?;
    if b.keys[1] == b.keys[0] {
        return Ok(v0);
    }
    let v1 = r.step(sweep_of(a), b.steps[1], q)?;
    let mut t = v0.add(&v1.add(&v0.scale(-1.0)).scale(b.weight(x)));
    t.v = b.lerp(x, v0.v, v1.v);
    Ok(t)
}

/// One quantity read where another (not the prescribed one) takes the value x: the angle a
/// moment turns the joint to under angle control, the moment that turns it to an angle under
/// load control. Its weight moves with the parameters: no exact derivative.
fn inverse(a: &Args, r: &dyn Reader, key: Quantity, value: Quantity) -> Result<Tangent, Missing> {
    if r.n() > 0 {
        return Err(Missing::Uncovered(format!(
            "{}: a value read where a result takes x is not covered by exact sensitivities",
            sweep_of(a)
        )));
    }
    let view = view_of(a, r)?;
    let x = a.at.unwrap_or(f64::NAN);
    let key_at = |k: usize| view.read(k, key).unwrap_or(f64::NAN);
    let found = (0..view.len().saturating_sub(1))
        .find(|&k| key_at(k).min(key_at(k + 1)) <= x && x <= key_at(k).max(key_at(k + 1)))
        .ok_or(Unread::Outside)
        .and_then(|k| {
            for j in [k, k + 1] {
                if view.unstable(j) {
                    return Err(Unread::Unstable(view.prescribed(j)));
                }
            }
            Ok(Bracket { steps: [k, k + 1], keys: [key_at(k), key_at(k + 1)] })
        });
    interpolate(a, r, value, found)
}

/// Whether a planar simulation prescribes its angles.
fn angle_control(a: &Args, r: &dyn Reader) -> Result<bool, Missing> {
    Ok(view_of(a, r)?.control() == Control::Angle)
}

/// The angle at an end of a planar simulation (its first step in dorsiflexion, its last in
/// plantarflexion), where that step lies on its side of neutral and is held.
fn range(a: &Args, r: &dyn Reader, plantar: bool) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let k = if plantar { view.len().saturating_sub(1) } else { 0 };
    let on_its_side = if plantar { view.prescribed(k) > 0.0 } else { view.prescribed(k) < 0.0 };
    if !on_its_side {
        return Err(Missing::Absent(format!("{} has no step on that side of neutral", sweep_of(a))));
    }
    if !view.accepted(k) || view.unstable(k) {
        return Err(Missing::Steps(format!(
            "{}: its end step at {} is not a held equilibrium",
            sweep_of(a),
            view.prescribed(k)
        )));
    }
    Ok(r.step(sweep_of(a), k, angle(0))?.scale(if plantar { 1.0 } else { -1.0 }))
}

fn mean_abs_strain(a: &Args, r: &dyn Reader) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let l = ligament_of(a, view)?;
    let steps = whole(a, view)?;
    let n = steps.len().max(1) as f64;
    let mut sum = Tangent::constant(0.0, r.n());
    for k in steps {
        sum = sum.add(&r.step(sweep_of(a), k, Quantity::Strain(l))?.abs());
    }
    // The value is the summary's, Σ|ε| / n; the derivatives are scaled by 1/n.
    let mean = sum.v / n;
    let mut t = sum.scale(1.0 / n);
    t.v = mean;
    Ok(t)
}

fn peak_ligament_force(a: &Args, r: &dyn Reader) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let steps = whole(a, view)?;
    let peak_of = |l: usize| argmax(view, steps.clone(), Quantity::Force(l)).map_or(f64::NAN, |p| p.1);
    let best = (0..view.ligaments().len()).reduce(|x, y| if peak_of(y) > peak_of(x) { y } else { x });
    let best = best.ok_or_else(|| Missing::Absent(format!("{} has no ligament", sweep_of(a))))?;
    peak(a, r, view, steps, None, Quantity::Force(best))
}

/// A ligament's 3D length at an end of the sweep over its neutral 3D length, − 1: a planar
/// sweep's carries the 3D attachments by the planar pose, a spatial sweep's cable is 3D.
fn length_change(a: &Args, r: &dyn Reader, plantar: bool) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    range(a, r, plantar)?;
    let k = if plantar { view.len() - 1 } else { 0 };
    let name = a.ligament.as_deref().unwrap_or("");
    match sweep_of(a) {
        SweepName::Planar(_) => r.named(Named::LengthChange(sweep_of(a), k, name)),
        SweepName::Spatial(_) => {
            let length = r.step(sweep_of(a), k, Quantity::Length(ligament_of(a, view)?))?;
            let change = length.ratio(&r.named(Named::Length3d(name))?);
            Ok(change.add(&Tangent::constant(-1.0, r.n())))
        }
    }
}

fn whole_peak(
    a: &Args,
    r: &dyn Reader,
    q: fn(&Args, &dyn SweepView) -> Result<Quantity, Missing>,
) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let q = q(a, view)?;
    peak(a, r, view, whole(a, view)?, None, q)
}

fn side_peak(
    a: &Args,
    r: &dyn Reader,
    plantar: bool,
    q: fn(&Args, &dyn SweepView) -> Result<Quantity, Missing>,
) -> Result<Tangent, Missing> {
    let view = view_of(a, r)?;
    let q = q(a, view)?;
    peak(a, r, view, side(view, whole(a, view)?, plantar), Some(0.0), q)
}

fn force(a: &Args, v: &dyn SweepView) -> Result<Quantity, Missing> {
    ligament_of(a, v).map(Quantity::Force)
}

fn strain(a: &Args, v: &dyn SweepView) -> Result<Quantity, Missing> {
    ligament_of(a, v).map(Quantity::Strain)
}

fn length(a: &Args, v: &dyn SweepView) -> Result<Quantity, Missing> {
    ligament_of(a, v).map(Quantity::Length)
}

fn contact(a: &Args, v: &dyn SweepView) -> Result<Quantity, Missing> {
    match &a.contact {
        None => Ok(Quantity::ContactTotal),
        Some(c) => v
            .contact(c)
            .map(Quantity::ContactForce)
            .ok_or_else(|| Missing::Absent(format!("{} has no contact pair {c}", sweep_of(a)))),
    }
}

fn at_quantity(
    a: &Args,
    r: &dyn Reader,
    q: fn(&Args, &dyn SweepView) -> Result<Quantity, Missing>,
) -> Result<Tangent, Missing> {
    let q = q(a, view_of(a, r)?)?;
    interpolated(a, r, q)
}

/// Every family of outputs, in the order `--list-outputs` prints them.
pub static FAMILIES: &[Family] = &[
    Family {
        grammar: "SIM.dorsiflexion_deg",
        meaning: "dorsiflexion range at the most negative load [deg, positive]",
        models: Models::Planar,
        keyword: "dorsiflexion_deg",
        tail: Tail::None,
        eval: |a, r| range(a, r, false),
        summary: Some(|_, s| s.dorsiflexion_deg),
    },
    Family {
        grammar: "SIM.plantarflexion_deg",
        meaning: "plantarflexion range at the most positive load [deg]",
        models: Models::Planar,
        keyword: "plantarflexion_deg",
        tail: Tail::None,
        eval: |a, r| range(a, r, true),
        summary: Some(|_, s| s.plantarflexion_deg),
    },
    Family {
        grammar: "SIM.total_range_deg",
        meaning: "dorsiflexion plus plantarflexion range [deg]",
        models: Models::Planar,
        keyword: "total_range_deg",
        tail: Tail::None,
        eval: |a, r| Ok(range(a, r, false)?.add(&range(a, r, true)?)),
        summary: Some(|_, s| s.total_range_deg),
    },
    Family {
        grammar: "SWEEP.peak_contact_force_n",
        meaning: "peak over the sweep of the contact pairs' summed force [N]",
        models: Models::Both,
        keyword: "peak_contact_force_n",
        tail: Tail::None,
        eval: |a, r| whole_peak(a, r, |_, _| Ok(Quantity::ContactTotal)),
        summary: Some(|_, s| whole_summary(s).map(|s| s.peak_contact_force_n)),
    },
    Family {
        grammar: "SIM.peak_contact_force_dorsi_n",
        meaning: "peak contact force over the dorsiflexion loads [N]",
        models: Models::Planar,
        keyword: "peak_contact_force_dorsi_n",
        tail: Tail::None,
        eval: |a, r| side_peak(a, r, false, |_, _| Ok(Quantity::ContactTotal)),
        summary: Some(|_, s| whole_summary(s).map(|s| s.peak_contact_force_dorsi_n)),
    },
    Family {
        grammar: "SIM.peak_contact_force_plantar_n",
        meaning: "peak contact force over the plantarflexion loads [N]",
        models: Models::Planar,
        keyword: "peak_contact_force_plantar_n",
        tail: Tail::None,
        eval: |a, r| side_peak(a, r, true, |_, _| Ok(Quantity::ContactTotal)),
        summary: Some(|_, s| whole_summary(s).map(|s| s.peak_contact_force_plantar_n)),
    },
    Family {
        grammar: "SWEEP.peak_force_n.LIG",
        meaning: "a ligament's peak force over the sweep [N]",
        models: Models::Both,
        keyword: "peak_force_n",
        tail: Tail::Ligament,
        eval: |a, r| whole_peak(a, r, force),
        summary: Some(|a, s| ligament_summary(a, s).map(|l| l.peak_force_n)),
    },
    Family {
        grammar: "SWEEP.peak_ligament_force_n",
        meaning: "the largest of the ligaments' peak forces [N]",
        models: Models::Both,
        keyword: "peak_ligament_force_n",
        tail: Tail::None,
        eval: peak_ligament_force,
        summary: Some(|_, s| whole_summary(s)?.ligaments.iter().map(|l| l.peak_force_n).reduce(f64::max)),
    },
    Family {
        grammar: "SIM.peak_force_dorsi_n.LIG",
        meaning: "a ligament's peak force over the dorsiflexion loads [N]",
        models: Models::Planar,
        keyword: "peak_force_dorsi_n",
        tail: Tail::Ligament,
        eval: |a, r| side_peak(a, r, false, force),
        summary: Some(|a, s| ligament_summary(a, s).map(|l| l.peak_force_dorsi_n)),
    },
    Family {
        grammar: "SIM.peak_force_plantar_n.LIG",
        meaning: "a ligament's peak force over the plantarflexion loads [N]",
        models: Models::Planar,
        keyword: "peak_force_plantar_n",
        tail: Tail::Ligament,
        eval: |a, r| side_peak(a, r, true, force),
        summary: Some(|a, s| ligament_summary(a, s).map(|l| l.peak_force_plantar_n)),
    },
    Family {
        grammar: "SWEEP.peak_strain.LIG",
        meaning: "a ligament's peak strain over the sweep (a fraction)",
        models: Models::Both,
        keyword: "peak_strain",
        tail: Tail::Ligament,
        eval: |a, r| whole_peak(a, r, strain),
        summary: Some(|a, s| ligament_summary(a, s).map(|l| l.peak_strain)),
    },
    Family {
        grammar: "SWEEP.mean_abs_strain.LIG",
        meaning: "mean of a ligament's |strain| over the sweep's steps (a fraction)",
        models: Models::Both,
        keyword: "mean_abs_strain",
        tail: Tail::Ligament,
        eval: mean_abs_strain,
        summary: Some(|a, s| ligament_summary(a, s).map(|l| l.mean_abs_strain)),
    },
    Family {
        grammar: "SWEEP.length_change_dorsi.LIG",
        meaning: "a ligament's 3D length at the most negative load (dorsiflexion) over its neutral length, - 1 (de Asla 2009's measure)",
        models: Models::Both,
        keyword: "length_change_dorsi",
        tail: Tail::Ligament,
        eval: |a, r| length_change(a, r, false),
        summary: None,
    },
    Family {
        grammar: "SWEEP.length_change_plantar.LIG",
        meaning: "a ligament's 3D length at the most positive load (plantarflexion) over its neutral length, - 1",
        models: Models::Both,
        keyword: "length_change_plantar",
        tail: Tail::Ligament,
        eval: |a, r| length_change(a, r, true),
        summary: None,
    },
    Family {
        grammar: "SIM.mean_peak_force_3d_n",
        meaning: "the simulation's calibration: mean peak 3D ligament force under its displacements [N]",
        models: Models::Planar,
        keyword: "mean_peak_force_3d_n",
        tail: Tail::None,
        eval: |a, r| r.named(Named::MeanPeak3d(sweep_of(a))),
        summary: Some(|_, s| Some(s.mean_peak_force_3d_n)),
    },
    Family {
        grammar: "SIM.theta_deg_at.M",
        meaning: "the paper's angle at the load M [deg, plantarflexion positive]",
        models: Models::Planar,
        keyword: "theta_deg_at",
        tail: Tail::At,
        eval: |a, r| match angle_control(a, r)? {
            true => inverse(a, r, Quantity::Moment, angle(0)),
            false => interpolated(a, r, angle(0)),
        },
        summary: None,
    },
    Family {
        grammar: "SIM.moment_nm_at.DEG",
        meaning:
            "the moment at the angle DEG [N*m]: that holds it under angle control, that reaches it under load control",
        models: Models::Planar,
        keyword: "moment_nm_at",
        tail: Tail::At,
        eval: |a, r| match angle_control(a, r)? {
            true if r.n() > 0 => {
                Err(Missing::Uncovered("the moment at an angle is not covered by exact sensitivities".into()))
            }
            true => interpolated(a, r, Quantity::Moment),
            false => inverse(a, r, angle(0), Quantity::Moment),
        },
        summary: None,
    },
    Family {
        grammar: "SWEEP.plantarflexion_deg_at.X",
        meaning: "plantarflexion at the value X of the sweep [deg]",
        models: Models::Both,
        keyword: "plantarflexion_deg_at",
        tail: Tail::At,
        eval: |a, r| interpolated(a, r, angle(0)),
        summary: None,
    },
    Family {
        grammar: "spatial.CASE.inversion_deg_at.X",
        meaning: "inversion at the value X of the sweep [deg] (ISB; eversion negative)",
        models: Models::Spatial,
        keyword: "inversion_deg_at",
        tail: Tail::At,
        eval: |a, r| interpolated(a, r, angle(1)),
        summary: None,
    },
    Family {
        grammar: "spatial.CASE.internal_rotation_deg_at.X",
        meaning: "internal rotation at the value X of the sweep [deg] (ISB; external negative)",
        models: Models::Spatial,
        keyword: "internal_rotation_deg_at",
        tail: Tail::At,
        eval: |a, r| interpolated(a, r, angle(2)),
        summary: None,
    },
    Family {
        grammar: "SWEEP.translation_mm_at.X.AXIS",
        meaning: "the TCS origin's translation along AXIS (x, y, z; z spatial only) at the value X [mm]",
        models: Models::Both,
        keyword: "translation_mm_at",
        tail: Tail::AtAxis,
        eval: |a, r| interpolated(a, r, Quantity::Translation(a.axis.unwrap_or(0))),
        summary: None,
    },
    Family {
        grammar: "SWEEP.force_n_at.X.LIG",
        meaning: "a ligament's force at the value X of the sweep [N]",
        models: Models::Both,
        keyword: "force_n_at",
        tail: Tail::AtLigament,
        eval: |a, r| at_quantity(a, r, force),
        summary: None,
    },
    Family {
        grammar: "SWEEP.strain_at.X.LIG",
        meaning: "a ligament's strain at the value X of the sweep (a fraction; 3D in spatial, planar in planar)",
        models: Models::Both,
        keyword: "strain_at",
        tail: Tail::AtLigament,
        eval: |a, r| at_quantity(a, r, strain),
        summary: None,
    },
    Family {
        grammar: "SWEEP.length_mm_at.X.LIG",
        meaning: "a ligament's length at the value X of the sweep [mm]",
        models: Models::Both,
        keyword: "length_mm_at",
        tail: Tail::AtLigament,
        eval: |a, r| at_quantity(a, r, length),
        summary: None,
    },
    Family {
        grammar: "SWEEP.contact_force_n_at.X[.CONTACT]",
        meaning: "the contact pairs' summed force (or one pair's) at the value X of the sweep [N]",
        models: Models::Both,
        keyword: "contact_force_n_at",
        tail: Tail::AtContact,
        eval: |a, r| at_quantity(a, r, contact),
        summary: None,
    },
    Family {
        grammar: "SWEEP.penetration_mm_at.X.CONTACT",
        meaning: "a contact pair's penetration at the value X of the sweep [mm] (negative: a gap)",
        models: Models::Both,
        keyword: "penetration_mm_at",
        tail: Tail::AtContact,
        eval: |a, r| {
            let q = match contact(a, view_of(a, r)?)? {
                Quantity::ContactForce(c) => Quantity::Penetration(c),
                _ => return Err(Missing::Absent(format!("{}: name the contact pair", sweep_of(a)))),
            };
            interpolated(a, r, q)
        },
        summary: None,
    },
    Family {
        grammar: "fit.LIG.A",
        meaning: "a ligament's fitted A [N] (fit.LIG.B: its B) in the base calibration",
        models: Models::Atlas,
        keyword: "fit",
        tail: Tail::Ligament,
        eval: |a, r| r.named(Named::Fit(a.ligament.as_deref().unwrap_or(""), a.parameter.unwrap_or(0))),
        summary: None,
    },
    Family {
        grammar: "frontal_angle.LIG",
        meaning: "the angle of a ligament's frontal-plane projection to the z axis [deg]",
        models: Models::Atlas,
        keyword: "frontal_angle",
        tail: Tail::Ligament,
        eval: |a, r| r.named(Named::FrontalAngle(a.ligament.as_deref().unwrap_or(""))),
        summary: None,
    },
    Family {
        grammar: "length_3d.LIG",
        meaning: "a ligament's 3D length at neutral [mm]",
        models: Models::Atlas,
        keyword: "length_3d",
        tail: Tail::Ligament,
        eval: |a, r| r.named(Named::Length3d(a.ligament.as_deref().unwrap_or(""))),
        summary: None,
    },
];

/// A simulation summary whose every step was accepted (peaks and means need them all).
fn whole_summary(s: &SimulationSummary) -> Option<&SimulationSummary> {
    (s.accepted_steps == s.steps).then_some(s)
}

fn ligament_summary<'a>(a: &Args, s: &'a SimulationSummary) -> Option<&'a LigamentSummary> {
    whole_summary(s)?.ligaments.iter().find(|l| Some(l.name.as_str()) == a.ligament.as_deref())
}

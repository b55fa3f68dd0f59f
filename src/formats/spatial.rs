//! A spatial sweep's table (spatial/NAME.csv): one row per moment, with the applied load, the
//! pose as a quaternion and a translation, the anatomical angles, every ligament's length,
//! strain and force, every contact's force and penetration, and how the step was solved.

use crate::experiment::spatial::SpatialCase;
use crate::io::table::{Table, Values};
use crate::spatial::model::SpatialState;
use crate::spatial::pose::anatomical_deg;
use crate::spatial::sweep::SpatialPoint;

/// The table of one case; cut ligaments have no columns. Rows not accepted carry NaN in every
/// result column and their reason. The applied moment includes the reaction that holds a
/// prescribed plantarflexion (a couple along the JCS's dual axis of α, so with x and y parts).
pub fn spatial_table(case: &SpatialCase, left: bool) -> Table {
    let points = &case.sweep.points;
    let states: Vec<Option<SpatialState>> =
        points.iter().map(|p| p.pose().map(|pose| case.model.state(&pose))).collect();
    let float = |f: &dyn Fn(&SpatialPoint) -> f64| Values::Float(points.iter().map(f).collect());
    let accepted = |f: &dyn Fn(&SpatialPoint) -> f64| {
        Values::Float(points.iter().map(|p| if p.accepted { f(p) } else { f64::NAN }).collect())
    };
    let of_state = |f: &dyn Fn(&SpatialState) -> f64| {
        Values::Float(states.iter().map(|s| s.as_ref().map_or(f64::NAN, f)).collect())
    };
    let mut t = Table::default();
    t.push("prescribed_nm", float(&|p| p.prescribed_nm));
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        t.push(format!("m_{axis}_nm"), float(&|p| p.load.moment[k] / 1000.0));
    }
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        t.push(format!("f_{axis}_n"), float(&|p| p.load.force[k]));
    }
    for (k, axis) in ["tx_mm", "ty_mm", "tz_mm"].into_iter().enumerate() {
        t.push(axis, accepted(&|p| p.x[3 + k]));
    }
    for (k, name) in ["qw", "qx", "qy", "qz"].into_iter().enumerate() {
        t.push(name, Values::Float(points.iter().map(|p| p.pose().map_or(f64::NAN, |pose| pose.wxyz()[k])).collect()));
    }
    // A prescribed plantarflexion is written exactly as given, not as computed back from the pose.
    let angle = |p: &SpatialPoint, k: usize| match (k, case.plantarflexion_deg, p.pose()) {
        (_, _, None) => f64::NAN,
        (0, Some(pf), Some(_)) => pf,
        (_, _, Some(pose)) => anatomical_deg(&pose, left)[k],
    };
    for (k, name) in ["plantarflexion_deg", "inversion_deg", "internal_rotation_deg"].into_iter().enumerate() {
        t.push(name, Values::Float(points.iter().map(|p| angle(p, k)).collect()));
    }
    for (k, c) in case.model.cables.iter().enumerate() {
        t.push(format!("length_{}_mm", c.name), of_state(&|s| s.cables[k].length));
        t.push(format!("strain_{}", c.name), of_state(&|s| s.cables[k].strain));
        t.push(format!("force_{}_n", c.name), of_state(&|s| s.cables[k].force));
    }
    for (k, c) in case.model.contacts.iter().enumerate() {
        t.push(format!("force_{}_n", c.name), of_state(&|s| s.contacts[k].force));
        t.push(format!("penetration_{}_mm", c.name), of_state(&|s| s.contacts[k].penetration));
    }
    t.push("residual", float(&|p| p.residual_l1));
    t.push("accepted", Values::Bool(points.iter().map(|p| Some(p.accepted)).collect()));
    let stability: Vec<Option<(f64, bool)>> = points.iter().map(|p| case.sweep.stability(p)).collect();
    t.push("stable", Values::Bool(stability.iter().map(|s| s.map(|s| s.1)).collect()));
    t.push("min_eigenvalue", Values::Float(stability.iter().map(|s| s.map_or(f64::NAN, |s| s.0)).collect()));
    t.push("reason", Values::Text(points.iter().map(|p| p.reason.map_or("", |r| r.name()).into()).collect()));
    t.push("method", Values::Text(points.iter().map(|p| p.method.name().into()).collect()));
    t.push("iterations", Values::Count(points.iter().map(|p| Some(u64::from(p.iterations))).collect()));
    t.push("evaluations", Values::Count(points.iter().map(|p| Some(u64::from(p.evaluations))).collect()));
    t
}

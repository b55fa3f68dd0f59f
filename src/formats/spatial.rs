//! A spatial sweep's table (spatial/NAME.csv): one row per value of the sweep, with the applied
//! load, the pose as a quaternion and a translation, the anatomical angles, every ligament's
//! length, strain and force, every contact's force and penetration, and how the step was
//! solved: read through the sweep's view, with the columns a planar table shares.

use super::tables::{status_columns, step_columns};
use crate::experiment::spatial::SpatialCase;
use crate::experiment::view::{Quantity, SweepView};
use crate::io::table::{Table, Values};
use crate::spatial::sweep::SpatialPoint;

/// The table of one case; cut ligaments have no columns. Rows not accepted carry NaN in every
/// result column and their reason. The first column is the value prescribed, `prescribed_nm`
/// for a moment's sweep or `prescribed_n` for a force's. The applied load is the couple and the
/// force at the force's point (summary.json's `point_mm`), the reaction that holds prescribed
/// coordinates included (a couple along the JCS's dual axis of α, so with x and y parts).
pub fn spatial_table(case: &SpatialCase) -> Table {
    let view: &dyn SweepView = case;
    let points = &case.sweep.points;
    let n = view.len();
    let float = |f: &dyn Fn(&SpatialPoint) -> f64| Values::Float(points.iter().map(f).collect());
    let read = |q: Quantity| Values::Float((0..n).map(|k| view.read(k, q).unwrap_or(f64::NAN)).collect());
    let mut t = Table::default();
    t.push(format!("prescribed_{}", case.load.direction.kind.suffix()), float(&|p| p.prescribed));
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        t.push(format!("m_{axis}_nm"), float(&|p| p.load.moment[k] / 1000.0));
    }
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        t.push(format!("f_{axis}_n"), float(&|p| p.load.force[k]));
    }
    for (k, axis) in ["tx_mm", "ty_mm", "tz_mm"].into_iter().enumerate() {
        t.push(axis, read(Quantity::Translation(k)));
    }
    for (k, name) in ["qw", "qx", "qy", "qz"].into_iter().enumerate() {
        t.push(name, Values::Float(points.iter().map(|p| p.pose().map_or(f64::NAN, |pose| pose.wxyz()[k])).collect()));
    }
    for (k, name) in ["plantarflexion_deg", "inversion_deg", "internal_rotation_deg"].into_iter().enumerate() {
        t.push(name, read(Quantity::Angle(k)));
    }
    status_columns(&mut t, view);
    for (l, name) in view.ligaments().iter().enumerate() {
        t.push(format!("length_{name}_mm"), read(Quantity::Length(l)));
        t.push(format!("strain_{name}"), read(Quantity::Strain(l)));
        t.push(format!("force_{name}_n"), read(Quantity::Force(l)));
    }
    t.push("contact_force_n", read(Quantity::ContactTotal));
    for (c, name) in view.contacts().iter().enumerate() {
        t.push(format!("force_{name}_n"), read(Quantity::ContactForce(c)));
        t.push(format!("penetration_{name}_mm"), read(Quantity::Penetration(c)));
    }
    step_columns(&mut t, view, Vec::new());
    t
}

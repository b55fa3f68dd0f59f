//! The spatial statics end to end: the locked 6-DOF model against every 3D-cable parent run in
//! results/ (to 1e-9), every step of the bundled spatial experiments balanced again from its
//! CSV's pose alone by an implementation written here, and the sectioning sequence's outputs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use talus::experiment::load::{Axis, Direction};
use talus::experiment::Experiment;
use talus::geometry::atlas::Atlas;
use talus::spatial::equilibrium::{SpatialSolver, Start, PLANAR};
use talus::spatial::model::{Load, SpatialModel};
use talus::spatial::pose::{Chart, SpatialPose};
use talus::spatial::sweep::{spatial_sweep, SpatialLoading};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A CSV as columns of strings by header.
fn columns(path: &Path) -> (usize, HashMap<String, Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let headers: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    let mut out = HashMap::new();
    for (k, h) in headers.iter().enumerate() {
        out.insert(h.clone(), rows.iter().map(|row| row[k].to_string()).collect());
    }
    (rows.len(), out)
}

fn float(c: &HashMap<String, Vec<String>>, name: &str, i: usize) -> f64 {
    c.get(name).unwrap_or_else(|| panic!("no column {name}"))[i].parse().unwrap()
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{what}: {a} vs {b} ({:e})", a - b);
}

/// With β, γ and tz held at zero, the 6-DOF model is the planar motion of the 3D cables and
/// spheres: every parent run in results/ (the paper's three simulations, the angle-controlled
/// sweep) is reproduced step by step to 1e-9 — pose, strains, sagittal forces, penetrations.
#[test]
fn the_locked_six_dof_model_reproduces_every_parent_run() {
    let runs = [("experiments/paper.toml", "results/paper"), ("experiments/angle_sim2.toml", "results/angle_sim2")];
    let mut compared = 0;
    for (experiment, results) in runs {
        let e = Experiment::from_file(root().join(experiment)).unwrap();
        for sim in &e.file.simulations {
            let path = root().join(results).join(format!("{}_parent.csv", sim.name));
            let (n, parent) = columns(&path);
            let atlas = e.modified_atlas(sim).unwrap();
            let model = SpatialModel::new(&atlas, e.file.law, &[]).unwrap();
            let points = locked_points(&model, sim.control.unwrap_or_default(), &parent, n);
            for (i, (x, load)) in points.iter().enumerate() {
                let what = |c: &str| format!("{} {} row {i} {c}", path.display(), sim.name);
                close(-x[0].to_degrees(), float(&parent, "theta_deg", i), &what("theta"));
                close(x[3], float(&parent, "px_mm", i), &what("px"));
                close(x[4], float(&parent, "py_mm", i), &what("py"));
                close(-load.moment.z / 1000.0, float(&parent, "m_ext_nm", i), &what("moment"));
                let pose = SpatialPose::from_chart(x);
                let s = model.state(&pose);
                for (k, c) in model.cables.iter().enumerate() {
                    close(s.cables[k].strain, float(&parent, &format!("strain_{}", c.name), i), &what(&c.name));
                    let sagittal = s.cables[k].vector.xy().norm();
                    close(sagittal, float(&parent, &format!("force_{}_n", c.name), i), &what(&c.name));
                }
                for (k, c) in model.contacts.iter().enumerate() {
                    let col = format!("penetration_{}_mm", c.name);
                    close(s.contacts[k].penetration, float(&parent, &col, i), &what(&col));
                }
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 51 * 3 + 56);
}

/// The locked model's equilibria at the parent's prescribed values: moments through a sweep;
/// angles (α held too) one after another from neutral.
fn locked_points(
    model: &SpatialModel,
    control: talus::statics::sweep::Control,
    parent: &HashMap<String, Vec<String>>,
    n: usize,
) -> Vec<(Chart, Load)> {
    let solver = SpatialSolver::new();
    if control == talus::statics::sweep::Control::Moment {
        let moments: Vec<f64> = (0..n).map(|i| float(parent, "m_ext_nm", i)).collect();
        let loading = SpatialLoading::moments(
            Direction::named(Axis::Plantarflexion, false).unit,
            moments,
            PLANAR,
            Chart::zeros(),
        );
        let sweep = spatial_sweep(model, &loading, &solver);
        return sweep
            .points
            .iter()
            .map(|p| {
                assert!(p.accepted, "{p:?}");
                (p.x, p.load)
            })
            .collect();
    }
    let mut held = PLANAR;
    held[0] = true;
    let angles: Vec<f64> = (0..n).map(|i| float(parent, "theta_deg", i)).collect();
    // Outward from neutral, each angle reached from its neighbour's equilibrium.
    let zero = angles.iter().position(|a| *a >= 0.0).unwrap();
    let mut found = vec![None; n];
    for order in [(zero..n).collect::<Vec<_>>(), (0..zero).rev().collect()] {
        let mut x = Chart::zeros();
        for i in order {
            let mut target = x;
            target[0] = -angles[i].to_radians();
            let none = Load::default();
            let eq = solver.continue_to(model, &held, Start::at(&x, &none), (&target, &none), |_, _| true).unwrap();
            x = eq.x;
            found[i] = Some((eq.x, eq.load));
        }
    }
    found.into_iter().map(Option::unwrap).collect()
}

/// R(q) of a unit quaternion (w, x, y, z), written out.
fn rotation(w: f64, x: f64, y: f64, z: f64) -> Matrix3<f64> {
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// |ΣF| + |ΣM| on the TCS at row i of a spatial CSV, from its pose and applied load alone, with
/// the atlas's numbers, Funk's law and Hertz's written out here (no talus function); and the
/// rounding of that sum by this route, 8ε times the sum of the magnitudes of its terms: two
/// routes to the same sum of loads of ~1e4 N·mm differ by up to ~1e-10.
fn balance(atlas: &Atlas, cut: &[String], c: &HashMap<String, Vec<String>>, i: usize) -> (f64, f64) {
    let r = rotation(float(c, "qw", i), float(c, "qx", i), float(c, "qy", i), float(c, "qz", i));
    let t = Vector3::new(float(c, "tx_mm", i), float(c, "ty_mm", i), float(c, "tz_mm", i));
    let f_ext = Vector3::new(float(c, "f_x_n", i), float(c, "f_y_n", i), float(c, "f_z_n", i));
    let m_ext = Vector3::new(float(c, "m_x_nm", i), float(c, "m_y_nm", i), float(c, "m_z_nm", i)) * 1000.0;
    let (mut force, mut moment) = (f_ext, m_ext + t.cross(&f_ext));
    let mut magnitude = force.abs().sum() + moment.abs().sum();
    let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
    for l in atlas.ligaments.iter().filter(|l| !cut.contains(&l.name)) {
        let slack = (v(&l.tcs) - v(&l.tfs)).norm() / (1.0 + l.reference_strain);
        let p = r * v(&l.tcs) + t;
        let d = p - v(&l.tfs);
        let strain = (d.norm() - slack) / slack;
        let f = if strain > 0.0 { l.a * ((l.b * strain).exp() - 1.0) } else { 0.0 };
        let pull = -d / d.norm() * f;
        force += pull;
        moment += p.cross(&pull);
        magnitude += pull.abs().sum() + p.cross(&pull).abs().sum();
    }
    for k in &atlas.contacts {
        let p = r * v(&k.tcs_center) + t;
        let d = p - v(&k.tfs_center);
        let delta = d.norm() + k.tcs_radius - k.tfs_radius;
        if delta > 0.0 {
            let stiffness = 2.0 * k.e / (3.0 * (1.0 - k.nu * k.nu))
                * (k.tfs_radius * k.tcs_radius / (k.tfs_radius - k.tcs_radius)).sqrt();
            let push = -d / d.norm() * stiffness * delta.powf(1.5);
            force += push;
            moment += p.cross(&push);
            magnitude += push.abs().sum() + p.cross(&push).abs().sum();
        }
    }
    (force.abs().sum() + moment.abs().sum(), 8.0 * f64::EPSILON * magnitude)
}

/// Every accepted step of experiments/spatial.toml and sprain.toml balances to 1e-10 when its
/// net load is computed again from the CSV's quaternion, translation and applied load alone;
/// every step of the bundled runs is accepted; and results/spatial and results/sprain hold
/// exactly the tables this talus writes.
#[test]
fn every_spatial_step_balances_from_its_csv_pose_alone() {
    let dir = tempfile::tempdir().unwrap();
    let mut worst: f64 = 0.0;
    let mut rows = 0;
    for name in ["spatial", "sprain"] {
        let e = Experiment::from_file(root().join(format!("experiments/{name}.toml"))).unwrap();
        let out = dir.path().join(name);
        let folder = talus::jobs::Folder::new(&out);
        let run = talus::jobs::run::run(&e, &root().join(format!("experiments/{name}.toml")), &folder, false).unwrap();
        assert_eq!(run.failure(), None);
        let summary = run.spatial_summary.as_ref().unwrap();
        for case in &summary.cases {
            let written = out.join("spatial").join(format!("{}.csv", case.name));
            // The bundled results are what this talus writes, byte for byte.
            let bundled = root().join("results").join(name).join("spatial").join(format!("{}.csv", case.name));
            assert!(
                std::fs::read(&written).unwrap() == std::fs::read(&bundled).unwrap(),
                "{} differs from {}",
                bundled.display(),
                written.display()
            );
            let (n, c) = columns(&written);
            for i in 0..n {
                assert_eq!(c["accepted"][i], "true", "{} row {i}", case.name);
                let (l1, rounding) = balance(&e.atlas, &case.cut, &c, i);
                worst = worst.max(l1);
                assert!(l1 < 1e-10 + rounding, "{} row {i}: {l1:e} (rounding {rounding:e})", case.name);
                rows += 1;
            }
        }
    }
    eprintln!("{rows} rows, worst recomputed |F|+|M| {worst:e}");
    assert_eq!(rows, 3 * 51 + 12 * 41);
}

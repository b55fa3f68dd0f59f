//! The spatial model: the atlas's six ligaments as 3D cables and its two Hertz sphere pairs,
//! between the fixed TFS and the TCS in six degrees of freedom. One element type serves both:
//! a pull of magnitude f(l) from a point fixed on the TFS toward a point carried by the TCS
//! (a cable, Eqs. 3–9 in 3D, with the law of Eq. 6; a contact, Eqs. 11–16 and 18 in 3D).
//!
//! The residual is the net load on the TCS as generalised forces in the chart
//! x = (α, β, γ, t): Q = (Bᵀ·M_t, F), with F the net force, M_t the net moment about the TCS
//! origin and B the joint coordinate system's axes (`super::pose::jcs_axes`). Its Jacobian
//! dQ/dx is exact: the elements' stiffness in the twist of the TCS about its origin, times B
//! for the rotation columns, and the chart's own curvature (dB/dα, dB/dβ).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::pose::{jcs_axes_of, Chart, SpatialPose, ALPHA, BETA};
use crate::error::{Error, Result};
use crate::geometry::atlas::{point3, Atlas};
use crate::model::contact::{hertz, hertz_energy, hertz_stiffness};
use crate::model::law::Law;

/// A ligament as a 3D cable: tension-only, slack at its neutral length over 1 + ε₀.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialCable {
    /// The ligament.
    pub name: String,
    /// Attachment on the TFS \[mm\].
    pub tfs: Vector3<f64>,
    /// Attachment on the TCS, in its own frame \[mm\].
    pub tcs: Vector3<f64>,
    /// Slack length \[mm\] (Eq. 7 in 3D).
    pub slack_length: f64,
    /// The ligament law (Eq. 6).
    pub law: Law,
    /// Its [A, B].
    pub params: [f64; 2],
}

/// A Hertz sphere pair: the female sphere on the TFS, the male one carried by the TCS.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialContact {
    /// The pair.
    pub name: String,
    /// Female centre O_a on the TFS \[mm\].
    pub tfs_center: Vector3<f64>,
    /// Male centre in the TCS frame \[mm\].
    pub tcs_center: Vector3<f64>,
    /// r_b − r_a \[mm\], so that δ = |O_b − O_a| + r_b − r_a (Eq. 13).
    pub offset: f64,
    /// K [N/mm^1.5] (Eq. 12).
    pub stiffness: f64,
}

/// The external load on the TCS, in TFS components: a couple and a force acting at a point
/// fixed on the TCS (Eq. 19's M_ext and F_ext in 3D), so that the force's moment follows the pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Load {
    /// The couple \[N·mm\].
    pub moment: Vector3<f64>,
    /// Force \[N\].
    pub force: Vector3<f64>,
    /// Where the force acts, in the TCS frame \[mm\].
    pub point: Vector3<f64>,
}

impl Load {
    /// The force's lever from the TCS origin at a rotation, R·point.
    fn lever(&self, rotation: &Matrix3<f64>) -> Vector3<f64> {
        rotation * self.point
    }

    /// Its moment about the TCS origin at a pose, M + (R·point) × F: the rotation is made only
    /// where the force has a lever (a moment sweep's predictor makes none).
    pub(crate) fn moment_about_tcs(&self, rotation: impl FnOnce() -> Matrix3<f64>) -> Vector3<f64> {
        if self.point == Vector3::zeros() || self.force == Vector3::zeros() {
            return self.moment;
        }
        self.moment + self.lever(&rotation()).cross(&self.force)
    }
}

/// The spatial model.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialModel {
    /// The ligaments that are not cut, in atlas order.
    pub cables: Vec<SpatialCable>,
    /// The contact pairs.
    pub contacts: Vec<SpatialContact>,
}

/// What one cable does at a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialCableState {
    /// Length \[mm\].
    pub length: f64,
    /// Strain (Eq. 7).
    pub strain: f64,
    /// Force magnitude \[N\] (Eq. 8), zero when slack.
    pub force: f64,
    /// The force on the TCS \[N\].
    pub vector: Vector3<f64>,
}

/// What one contact pair does at a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialContactState {
    /// Penetration δ \[mm\] (Eq. 13); negative is a gap.
    pub penetration: f64,
    /// Force K δ^1.5 \[N\] (Eq. 11), zero when δ ≤ 0.
    pub force: f64,
    /// The force on the TCS \[N\] (Eq. 16).
    pub vector: Vector3<f64>,
}

/// Every element's state at a pose.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialState {
    /// Per cable of the model.
    pub cables: Vec<SpatialCableState>,
    /// Per contact pair.
    pub contacts: Vec<SpatialContactState>,
}

/// The net load on the TCS (its moment about the TCS origin) and their derivatives in the
/// twist of the TCS about its origin (ω, δt), summed element by element; the chart's B is
/// applied once, to the sums.
struct Assembly {
    force: Vector3<f64>,
    moment: Vector3<f64>,
    d_force_w: Matrix3<f64>,
    d_force_t: Matrix3<f64>,
    d_moment_w: Matrix3<f64>,
    d_moment_t: Matrix3<f64>,
}

/// The cross-product matrix: skew(a)·b = a × b.
fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The pull of one element at a pose: the moving point p = R·local + t, its lever r = R·local,
/// and the unit vector and length from the fixed point to p.
struct Pull {
    p: Vector3<f64>,
    r: Vector3<f64>,
    unit: Vector3<f64>,
    length: f64,
}

impl Pull {
    fn new(fixed: &Vector3<f64>, local: &Vector3<f64>, rotation: &Matrix3<f64>, t: &Vector3<f64>) -> Pull {
        let r = rotation * local;
        let p = r + t;
        let d = p - fixed;
        let length = d.norm();
        Pull { p, r, unit: d / length, length }
    }
}

impl Assembly {
    /// Adds a pull of magnitude `f` toward the fixed point, with df/dl = `df`, at the lever r
    /// from the TCS origin: F = −u f, M_t = r × F, and with dp = ω × r + δt, dr = ω × r and
    /// dF = −K dp for K = (f/l)(I − u uᵀ) + f' u uᵀ: dF/dω = K[r]× = −([r]×K)ᵀ, dF/dδt = −K,
    /// dM_t/dω = [F]×[r]× + [r]×K[r]×, dM_t/dδt = −[r]×K.
    #[inline]
    fn add(&mut self, pull: &Pull, f: f64, df: f64) {
        let u = pull.unit;
        let a = f / pull.length;
        let k = Matrix3::from_diagonal_element(a) + u * u.transpose() * (df - a);
        let force = -u * f;
        let r = skew(&pull.r);
        let rk = r * k;
        // [F]×[r]× = r Fᵀ − (F·r) I.
        let fr = pull.r * force.transpose() - Matrix3::from_diagonal_element(force.dot(&pull.r));
        self.force += force;
        self.moment += pull.r.cross(&force);
        self.d_force_w -= rk.transpose();
        self.d_force_t -= k;
        self.d_moment_w += fr + rk * r;
        self.d_moment_t -= rk;
    }
}

impl SpatialCable {
    /// Strain and force (with dF/dl) at a pull's length; at exactly zero strain the stiffness
    /// of loading out of slack when `taut_at_kink`.
    fn eval(&self, length: f64, taut_at_kink: bool) -> Option<(f64, f64, f64)> {
        let strain = (length - self.slack_length) / self.slack_length;
        if strain < 0.0 || (strain == 0.0 && !taut_at_kink) {
            return None;
        }
        let e = self.law.eval(self.params, strain);
        Some((strain, e.force, e.d_strain / self.slack_length))
    }
}

impl SpatialContact {
    /// Force K δ^1.5 and its derivative 1.5 K δ^0.5 at a centre distance, None without contact.
    fn eval(&self, length: f64) -> Option<(f64, f64)> {
        let delta = length + self.offset;
        (delta > 0.0).then(|| hertz(self.stiffness, delta))
    }
}

impl SpatialModel {
    /// The atlas in 3D with its literature (A, B) under `law`, without the ligaments named in
    /// `cut`. Err if the atlas is invalid or a cut name is not one of its ligaments.
    pub fn new(atlas: &Atlas, law: Law, cut: &[String]) -> Result<SpatialModel> {
        atlas.validate(std::path::Path::new("SpatialModel::new"))?;
        for name in cut {
            if !atlas.ligaments.iter().any(|l| &l.name == name) {
                let names: Vec<&str> = atlas.ligaments.iter().map(|l| l.name.as_str()).collect();
                return Err(Error::invalid(
                    "SpatialModel::new",
                    "sectioning",
                    "cut",
                    format!("{name:?}"),
                    &format!("is not a ligament of the atlas ({})", names.join(", ")),
                ));
            }
        }
        let cables = atlas
            .ligaments
            .iter()
            .filter(|l| !cut.contains(&l.name))
            .map(|l| SpatialCable {
                name: l.name.clone(),
                tfs: point3(&l.tfs),
                tcs: point3(&l.tcs),
                slack_length: l.slack_length_3d(),
                law,
                params: [l.a, l.b],
            })
            .collect();
        let contacts = atlas
            .contacts
            .iter()
            .map(|c| SpatialContact {
                name: c.name.clone(),
                tfs_center: point3(&c.tfs_center),
                tcs_center: point3(&c.tcs_center),
                offset: c.tcs_radius - c.tfs_radius,
                stiffness: hertz_stiffness(c.e, c.nu, c.tfs_radius, c.tcs_radius),
            })
            .collect();
        Ok(SpatialModel { cables, contacts })
    }

    fn assemble(&self, x: &Chart, load: &Load, taut_at_kink: bool) -> (SpatialPose, Assembly) {
        let pose = SpatialPose::from_chart(x);
        let rotation = pose.matrix();
        let t = pose.translation;
        let mut sum = Assembly {
            force: load.force,
            moment: load.moment,
            d_force_w: Matrix3::zeros(),
            d_force_t: Matrix3::zeros(),
            d_moment_w: Matrix3::zeros(),
            d_moment_t: Matrix3::zeros(),
        };
        // The external force at a point of the TCS: its moment about the TCS origin r × F turns
        // with the TCS, d(r × F)/dω = [F]×[r]× = r Fᵀ − (F·r) I.
        if load.point != Vector3::zeros() && load.force != Vector3::zeros() {
            let r = load.lever(&rotation);
            sum.moment += r.cross(&load.force);
            sum.d_moment_w += r * load.force.transpose() - Matrix3::from_diagonal_element(load.force.dot(&r));
        }
        for c in &self.cables {
            let pull = Pull::new(&c.tfs, &c.tcs, &rotation, &t);
            if let Some((_, f, df)) = c.eval(pull.length, taut_at_kink) {
                sum.add(&pull, f, df);
            }
        }
        for c in &self.contacts {
            let pull = Pull::new(&c.tfs_center, &c.tcs_center, &rotation, &t);
            if let Some((f, df)) = c.eval(pull.length) {
                sum.add(&pull, f, df);
            }
        }
        (pose, sum)
    }

    /// The net load on the TCS, (F \[N\], M about the TFS origin \[N·mm\]), at a pose.
    pub fn wrench(&self, pose: &SpatialPose, load: &Load) -> Vector6<f64> {
        let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
        self.terms(pose, load, |f, m, _| {
            force += f;
            moment += m;
        });
        Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z)
    }

    /// The rounding floor of [`SpatialModel::wrench`]'s |ΣF| + |ΣM| at a pose: ε times the
    /// summed magnitudes of its terms (each element's force and moment, the load's), and each
    /// element's stiffness times the rounding of its length (ε times its points' distances from
    /// the origin), carried to the net load with its lever. Where it nears the acceptance
    /// tolerance (thousands of newtons, stiff contacts), no pose can be shown to balance to 1e-10
    /// in double precision.
    pub(crate) fn wrench_rounding(&self, pose: &SpatialPose, load: &Load) -> f64 {
        let mut floor = 0.0;
        self.terms(pose, load, |f, m, (stiffness, reach)| {
            let length_rounding = stiffness.abs() * f64::EPSILON * reach;
            floor += f64::EPSILON * (f.abs().sum() + m.abs().sum()) + length_rounding * (1.0 + reach) * 3.0;
        });
        floor
    }

    /// Each term of the net load at a pose, (F, M about the TFS origin), with its element's
    /// (df/dl, the larger distance of its points from the origin): the load's (no element:
    /// zero stiffness), then each taut cable's and each touching contact's.
    fn terms(&self, pose: &SpatialPose, load: &Load, mut term: impl FnMut(Vector3<f64>, Vector3<f64>, (f64, f64))) {
        let rotation = pose.matrix();
        let t = pose.translation;
        let at = if load.point == Vector3::zeros() { t } else { load.lever(&rotation) + t };
        term(load.force, load.moment + at.cross(&load.force), (0.0, 0.0));
        let mut add = |pull: &Pull, fixed: &Vector3<f64>, f: f64, df: f64| {
            let pulled = -pull.unit * f;
            term(pulled, pull.p.cross(&pulled), (df, pull.p.norm().max(fixed.norm())));
        };
        for c in &self.cables {
            let pull = Pull::new(&c.tfs, &c.tcs, &rotation, &t);
            if let Some((_, f, df)) = c.eval(pull.length, false) {
                add(&pull, &c.tfs, f, df);
            }
        }
        for c in &self.contacts {
            let pull = Pull::new(&c.tfs_center, &c.tcs_center, &rotation, &t);
            if let Some((f, df)) = c.eval(pull.length) {
                add(&pull, &c.tfs_center, f, df);
            }
        }
    }

    /// Generalised forces Q = (Bᵀ·M_t, F) in the chart and their exact Jacobian dQ/dx. A cable
    /// exactly at slack contributes the stiffness of loading out of slack, which lets Newton
    /// leave neutral (every ligament sits there at its kink).
    pub fn residual_and_jacobian(&self, x: &Chart, load: &Load) -> (Vector6<f64>, Matrix6<f64>) {
        self.generalised(x, load, true)
    }

    /// As [`SpatialModel::residual_and_jacobian`], with a cable at its kink counted slack when
    /// `taut_at_kink` is false: the stiffness certainly there whichever way the joint moves.
    pub fn generalised(&self, x: &Chart, load: &Load, taut_at_kink: bool) -> (Vector6<f64>, Matrix6<f64>) {
        let (pose, sum) = self.assemble(x, load, taut_at_kink);
        let b = jcs_axes_of(&pose.matrix());
        let bt = b.transpose();
        // In the chart, dω = B dα: the rotation columns are the twist's times B.
        let m_t = sum.moment;
        let q_rot = bt * m_t;
        let mut d_q_rot_w = bt * sum.d_moment_w * b;
        // The chart's curvature: ∂B/∂α = [0, Z × e2, Z × e3], ∂B/∂β = [0, 0, e2 × e3].
        let (e2, e3) = (b.column(1).into_owned(), b.column(2).into_owned());
        let z = Vector3::z();
        d_q_rot_w[(1, ALPHA)] += z.cross(&e2).dot(&m_t);
        d_q_rot_w[(2, ALPHA)] += z.cross(&e3).dot(&m_t);
        d_q_rot_w[(2, BETA)] += e2.cross(&e3).dot(&m_t);
        let mut jac = Matrix6::zeros();
        jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&d_q_rot_w);
        jac.fixed_view_mut::<3, 3>(0, 3).copy_from(&(bt * sum.d_moment_t));
        jac.fixed_view_mut::<3, 3>(3, 0).copy_from(&(sum.d_force_w * b));
        jac.fixed_view_mut::<3, 3>(3, 3).copy_from(&sum.d_force_t);
        let q = Vector6::new(q_rot.x, q_rot.y, q_rot.z, sum.force.x, sum.force.y, sum.force.z);
        (q, jac)
    }

    /// Elastic energy of the cables and contacts \[N·mm\]: with no external load, Q = −∂V/∂x.
    pub fn energy(&self, pose: &SpatialPose) -> f64 {
        let rotation = pose.matrix();
        let t = pose.translation;
        let cables: f64 = self
            .cables
            .iter()
            .map(|c| {
                let l = (rotation * c.tcs + t - c.tfs).norm();
                c.slack_length * c.law.energy(c.params, (l - c.slack_length) / c.slack_length)
            })
            .sum();
        let contacts: f64 = self
            .contacts
            .iter()
            .map(|c| hertz_energy(c.stiffness, (rotation * c.tcs_center + t - c.tfs_center).norm() + c.offset))
            .sum();
        cables + contacts
    }

    /// Cable k's state at a pose whose rotation matrix is `rotation`.
    pub(crate) fn cable_state(&self, k: usize, rotation: &Matrix3<f64>, t: &Vector3<f64>) -> SpatialCableState {
        let c = &self.cables[k];
        let pull = Pull::new(&c.tfs, &c.tcs, rotation, t);
        let strain = (pull.length - c.slack_length) / c.slack_length;
        let force = c.law.force(c.params, strain);
        SpatialCableState { length: pull.length, strain, force, vector: -pull.unit * force }
    }

    /// Contact pair k's state at a pose whose rotation matrix is `rotation`.
    pub(crate) fn contact_state(&self, k: usize, rotation: &Matrix3<f64>, t: &Vector3<f64>) -> SpatialContactState {
        let c = &self.contacts[k];
        let pull = Pull::new(&c.tfs_center, &c.tcs_center, rotation, t);
        let force = c.eval(pull.length).map_or(0.0, |e| e.0);
        SpatialContactState { penetration: pull.length + c.offset, force, vector: -pull.unit * force }
    }

    /// Every element's state at a pose.
    pub fn state(&self, pose: &SpatialPose) -> SpatialState {
        let (rotation, t) = (pose.matrix(), pose.translation);
        SpatialState {
            cables: (0..self.cables.len()).map(|k| self.cable_state(k, &rotation, &t)).collect(),
            contacts: (0..self.contacts.len()).map(|k| self.contact_state(k, &rotation, &t)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    pub(crate) fn bundled() -> Atlas {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019-map.toml");
        Atlas::from_file(&path).unwrap()
    }

    #[test]
    fn neutral_is_unloaded_and_a_cut_ligament_is_gone() {
        let m = SpatialModel::new(&bundled(), Law::Funk, &[]).unwrap();
        let (q, _) = m.residual_and_jacobian(&Chart::zeros(), &Load::default());
        assert!(q.abs().max() < 1e-12, "{q}");
        let cut = SpatialModel::new(&bundled(), Law::Funk, &["ATF".into(), "CF".into()]).unwrap();
        assert_eq!(cut.cables.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["ATT", "TC", "PTT", "PTF"]);
        let e = SpatialModel::new(&bundled(), Law::Funk, &["ACL".into()]).unwrap_err();
        assert!(e.to_string().contains("\"ACL\"") && e.to_string().contains("ATT, TC"), "{e}");
    }

    /// A hand-built case: one cable along −y from (0, 10, 0) to the TCS point (0, 0, 0), A = 2,
    /// B = 10, strained 10 % by t = (0, −1, 0): it pulls +y with 2(e − 1) N.
    #[test]
    fn a_single_cable_pulls_with_its_law() {
        let m = SpatialModel {
            cables: vec![SpatialCable {
                name: "L".into(),
                tfs: Vector3::new(0.0, 10.0, 0.0),
                tcs: Vector3::zeros(),
                slack_length: 10.0,
                law: Law::Funk,
                params: [2.0, 10.0],
            }],
            contacts: Vec::new(),
        };
        let x = Chart::new(0.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        let w = m.wrench(&SpatialPose::from_chart(&x), &Load::default());
        let f = 2.0 * (1f64.exp() - 1.0);
        assert!((w[1] - f).abs() < 1e-13 && w[0] == 0.0 && w[2] == 0.0, "{w}");
        // Its line passes through the TFS origin's y axis: no moment about the origin.
        assert!(w.fixed_rows::<3>(3).norm() < 1e-13);
    }

    fn model() -> SpatialModel {
        let mut m = SpatialModel::new(&bundled(), Law::Funk, &[]).unwrap();
        for c in &mut m.cables {
            c.params = [c.params[0] * 0.8, c.params[1] * 0.9];
        }
        m
    }

    proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(23), ..Default::default() })]

        /// The generalised forces are minus the energy's gradient, and the Jacobian is exact,
        /// against central differences, away from the kinks.
        #[test]
        fn residual_is_the_energy_gradient_and_the_jacobian_is_exact(
            a in -0.5f64..0.5, b in -0.3f64..0.3, g in -0.3f64..0.3,
            tx in -2.0f64..2.0, ty in -2.0f64..2.0, tz in -2.0f64..2.0,
            mx in -5e3f64..5e3, fz in -300.0f64..300.0, bx in -10.0f64..10.0, by in -30.0f64..5.0) {
            let m = model();
            let x = Chart::new(a, b, g, tx, ty, tz);
            let s = m.state(&SpatialPose::from_chart(&x));
            prop_assume!(s.cables.iter().all(|c| c.strain.abs() > 1e-4));
            prop_assume!(s.contacts.iter().all(|c| c.penetration.abs() > 1e-4));
            let (q0, _) = m.residual_and_jacobian(&x, &Load::default());
            let load = Load {
                moment: Vector3::new(mx, 0.3 * mx, -0.5 * mx),
                force: Vector3::new(0.2 * fz, fz, -0.1 * fz),
                point: Vector3::new(bx, by, 0.5 * bx),
            };
            let (q, jac) = m.residual_and_jacobian(&x, &load);
            for k in 0..6 {
                let h = if k < 3 { 1e-7 } else { 1e-6 };
                let mut dx = Chart::zeros();
                dx[k] = h;
                let dv = (m.energy(&SpatialPose::from_chart(&(x + dx))) - m.energy(&SpatialPose::from_chart(&(x - dx)))) / (2.0 * h);
                prop_assert!((dv + q0[k]).abs() <= 1e-6 * (q0.abs().max() + 1.0), "dV/dx{k} = {dv} vs {}", -q0[k]);
                let fd = (m.residual_and_jacobian(&(x + dx), &load).0 - m.residual_and_jacobian(&(x - dx), &load).0) / (2.0 * h);
                let scale = jac.column(k).abs().max() + q.abs().max() * 1e-3 + 1.0;
                for i in 0..6 {
                    prop_assert!((jac[(i, k)] - fd[i]).abs() <= 1e-5 * scale, "J[{i},{k}] = {} vs {}", jac[(i, k)], fd[i]);
                }
            }
            // The wrench and the generalised forces agree: Q = (Bᵀ (M_O − t × F), F).
            let w = m.wrench(&SpatialPose::from_chart(&x), &load);
            let t = Vector3::new(tx, ty, tz);
            let f = w.fixed_rows::<3>(0).into_owned();
            let mt = w.fixed_rows::<3>(3).into_owned() - t.cross(&f);
            let qr = super::super::pose::jcs_axes(a, b).transpose() * mt;
            prop_assert!((q.fixed_rows::<3>(0) - qr).abs().max() <= 1e-9 * (1.0 + qr.abs().max()));
            prop_assert!((q.fixed_rows::<3>(3) - f).abs().max() <= 1e-9 * (1.0 + f.abs().max()));
        }
    }
}

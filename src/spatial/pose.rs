//! The spatial pose of the TCS: a unit quaternion and a translation, p = R(q)·p_local + t, and
//! the joint coordinate system that names its rotation in anatomical terms.
//!
//! The angles follow the ISB recommendation for the ankle joint complex (Wu et al. 2002, J
//! Biomech 35:543, Section 2.4), whose tibial frame is this atlas's: X anterior, Y superior,
//! Z = X × Y (lateral for a right ankle). The rotation is the Cardan sequence
//! R = Rz(α)·Rx(β)·Ry(γ): α about the tibia's Z (e1, dorsiflexion positive), β about the floating
//! axis e2 = Rz(α)·X (inversion positive, right side), γ about the TCS's Y (e3, internal rotation
//! positive, right side). Outputs report plantarflexion = −α (the paper's sense), inversion = β
//! and internal rotation = γ for a right atlas; a left atlas (Z medial) mirrors the last two.

use nalgebra::{Matrix3, UnitQuaternion, Vector3, Vector6};

/// The pose of the TCS in the TFS frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialPose {
    /// Rotation from the TCS frame to the TFS frame.
    pub rotation: UnitQuaternion<f64>,
    /// Position of the TCS origin \[mm\].
    pub translation: Vector3<f64>,
}

/// The solver's chart: x = (α, β, γ \[rad\], tx, ty, tz \[mm\]), the joint coordinates and the
/// translation.
pub type Chart = Vector6<f64>;

/// Index of each joint coordinate in the [`Chart`].
pub(crate) const ALPHA: usize = 0;
/// The floating-axis rotation β.
pub(crate) const BETA: usize = 1;
/// The rotation γ about the TCS's superior axis.
pub(crate) const GAMMA: usize = 2;

impl SpatialPose {
    /// The neutral pose: the TCS frame equals the TFS frame.
    pub fn neutral() -> SpatialPose {
        SpatialPose { rotation: UnitQuaternion::identity(), translation: Vector3::zeros() }
    }

    /// The pose of chart coordinates: q = q_z(α)·q_x(β)·q_y(γ), normalised.
    pub fn from_chart(x: &Chart) -> SpatialPose {
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), x[ALPHA])
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), x[BETA])
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), x[GAMMA]);
        SpatialPose {
            rotation: UnitQuaternion::new_normalize(*q.quaternion()),
            translation: x.fixed_rows::<3>(3).into(),
        }
    }

    /// The rotation matrix R(q).
    pub fn matrix(&self) -> Matrix3<f64> {
        *self.rotation.to_rotation_matrix().matrix()
    }

    /// The joint coordinates (α, β, γ) \[rad\] of the rotation (β within ±90°).
    pub fn angles(&self) -> [f64; 3] {
        cardan_angles(&self.matrix())
    }

    /// The chart coordinates of this pose.
    pub fn chart(&self) -> Chart {
        let [a, b, g] = self.angles();
        let t = self.translation;
        Chart::new(a, b, g, t.x, t.y, t.z)
    }

    /// The quaternion as (w, x, y, z), w ≥ 0.
    pub(crate) fn wxyz(&self) -> [f64; 4] {
        let q = self.rotation.quaternion();
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.w, s * q.i, s * q.j, s * q.k]
    }
}

/// (α, β, γ) of R = Rz(α)·Rx(β)·Ry(γ): R₂₁ = sin β, R₀₁ = −sin α cos β, R₁₁ = cos α cos β,
/// R₂₀ = −cos β sin γ, R₂₂ = cos β cos γ.
pub(crate) fn cardan_angles(r: &Matrix3<f64>) -> [f64; 3] {
    let beta = r[(2, 1)].clamp(-1.0, 1.0).asin();
    [(-r[(0, 1)]).atan2(r[(1, 1)]), beta, (-r[(2, 0)]).atan2(r[(2, 2)])]
}

/// The three axes of the joint coordinate system at the chart's angles, as the columns of B:
/// e1 = Z, e2 = Rz(α)·X, e3 = R·Y, so that the angular velocity is ω = B·(α̇, β̇, γ̇).
pub(crate) fn jcs_axes(alpha: f64, beta: f64) -> Matrix3<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    Matrix3::new(0.0, ca, -sa * cb, 0.0, sa, ca * cb, 1.0, 0.0, sb)
}

/// The same axes from the rotation matrix, without trigonometry: e3 is R's second column and
/// e2 = (R₁₁, −R₀₁, 0)/cos β (cos β > 0 within the chart).
pub(crate) fn jcs_axes_of(r: &Matrix3<f64>) -> Matrix3<f64> {
    let c = r[(1, 1)].hypot(r[(0, 1)]);
    Matrix3::new(0.0, r[(1, 1)] / c, r[(0, 1)], 0.0, -r[(0, 1)] / c, r[(1, 1)], 1.0, 0.0, r[(2, 1)])
}

/// The dual basis of B's columns, B⁻ᵀ = [e2 × e3, e3 × e1, e1 × e2] / det B, so that Bᵀ·m = v
/// is m = B⁻ᵀ·v; None where B is singular (β at ±90°, outside the chart).
pub(crate) fn dual_axes(b: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (e1, e2, e3) = (b.column(0), b.column(1), b.column(2));
    let (d1, d2, d3) = (e2.cross(&e3), e3.cross(&e1), e1.cross(&e2));
    let det = e1.dot(&d1);
    (det.abs() > 1e-12).then(|| Matrix3::from_columns(&[d1, d2, d3]) / det)
}

/// The anatomical angles of a pose \[deg\]: (plantarflexion, inversion, internal rotation),
/// each positive in its named sense (see the module's convention); `left` mirrors the last two.
pub fn anatomical_deg(pose: &SpatialPose, left: bool) -> [f64; 3] {
    let [a, b, g] = pose.angles();
    let mirror = if left { -1.0 } else { 1.0 };
    // `+ 0.0` turns −0 into 0, so that neutral prints as 0.
    [-a.to_degrees() + 0.0, mirror * b.to_degrees() + 0.0, mirror * g.to_degrees() + 0.0]
}

/// The convention, as each output's metadata states it.
pub(crate) const CONVENTION: &str =
    "ISB joint coordinate system for the ankle (Wu et al. 2002): R = Rz(alpha) Rx(beta) Ry(gamma) \
in the TFS frame (x anterior, y superior, z = x cross y); plantarflexion = -alpha about the tibial z, inversion = beta \
about the floating axis Rz(alpha) x, internal rotation = gamma about the TCS's y; for a left atlas inversion and \
internal rotation change sign";

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, Unit};

    /// A pose from a quaternion's four numbers (w, x, y, z) and a translation; None unless the
    /// quaternion has a finite, non-zero norm.
    fn from_parts(wxyz: [f64; 4], translation: Vector3<f64>) -> Option<SpatialPose> {
        let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
        let n = q.norm();
        (n.is_finite() && n > 0.0 && translation.iter().all(|v| v.is_finite()))
            .then(|| SpatialPose { rotation: Unit::new_normalize(q), translation })
    }

    #[test]
    fn the_chart_and_the_quaternion_agree_and_round_trip() {
        let x = Chart::new(-0.4, 0.2, 0.3, 1.0, -2.0, 0.5);
        let pose = SpatialPose::from_chart(&x);
        let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -0.4)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.2)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3);
        assert!((pose.matrix() - r.matrix()).abs().max() < 1e-15);
        assert!((pose.chart() - x).abs().max() < 1e-15);
        let again = from_parts(pose.wxyz(), pose.translation).unwrap();
        assert!((again.matrix() - pose.matrix()).abs().max() < 1e-15);
        assert!(from_parts([0.0; 4], Vector3::zeros()).is_none());
    }

    #[test]
    fn the_jcs_axes_are_the_angular_velocity_basis() {
        // ω× = Ṙ Rᵀ; for each angle, its column of B is the axis of the partial rotation.
        let x = Chart::new(0.3, -0.25, 0.4, 0.0, 0.0, 0.0);
        let b = jcs_axes(x[0], x[1]);
        let r = SpatialPose::from_chart(&x).matrix();
        assert!((jcs_axes_of(&r) - b).abs().max() < 1e-15);
        let dual = dual_axes(&b).unwrap();
        assert!((dual.transpose() * b - Matrix3::identity()).abs().max() < 1e-15);
        for k in 0..3 {
            let mut dx = Chart::zeros();
            dx[k] = 1e-7;
            let dr = (SpatialPose::from_chart(&(x + dx)).matrix() - SpatialPose::from_chart(&(x - dx)).matrix()) / 2e-7;
            let w = dr * r.transpose();
            let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            assert!((omega - b.column(k)).abs().max() < 1e-8, "axis {k}: {omega} vs {}", b.column(k));
        }
    }

    #[test]
    fn anatomical_signs_follow_the_paper_and_the_isb() {
        // A rotation about −z lifts the heel: plantarflexion.
        let plantar = SpatialPose::from_chart(&Chart::new(-0.2, 0.0, 0.0, 0.0, 0.0, 0.0));
        assert!((anatomical_deg(&plantar, false)[0] - 0.2f64.to_degrees()).abs() < 1e-12);
        // About +x the superior axis turns lateral (+z, right side): the sole faces medially.
        let inverted = SpatialPose::from_chart(&Chart::new(0.0, 0.1, 0.0, 0.0, 0.0, 0.0));
        assert!(inverted.matrix()[(2, 1)] > 0.0);
        assert!(anatomical_deg(&inverted, false)[1] > 0.0 && anatomical_deg(&inverted, true)[1] < 0.0);
        // About +y the anterior axis turns medial (−z): the toes point inward.
        let internal = SpatialPose::from_chart(&Chart::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0));
        assert!(internal.matrix()[(2, 0)] < 0.0 && anatomical_deg(&internal, false)[2] > 0.0);
        assert_eq!(anatomical_deg(&SpatialPose::neutral(), false), [0.0; 3]);
    }
}

//! A central force between a point fixed on the TFS and a point carried by the TCS: the common
//! geometry of a cable (Eqs. 3–5, 8, 9) and of a contact pair (Eqs. 13–16, 18).

use nalgebra::{Matrix2, Matrix3, SVector, Vector2, Vector3};

use crate::geometry::pose::{cross2, perp, Pose};
use crate::solver::dual::Real;

/// Distance between two points of any dimension (Eq. 3).
pub fn distance<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> f64 {
    (b - a).norm()
}

/// Engineering strain of a segment of slack length `slack` (Eq. 7).
pub fn strain<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>, slack: f64) -> f64 {
    (distance(a, b) - slack) / slack
}

/// A pose q = (θ, px, py) over any [`Real`] with sin θ and cos θ computed once, so that the
/// spans of all the elements at one pose share them (R(θ) of Eq. 1).
#[derive(Clone, Copy, Debug)]
pub struct PlacementOf<T> {
    /// sin θ.
    pub sin: T,
    /// cos θ.
    pub cos: T,
    /// Translation (px, py) \[mm\].
    pub p: [T; 2],
}

impl<T: Real> PlacementOf<T> {
    /// The placement of q = (θ, px, py).
    pub fn new(q: [T; 3]) -> PlacementOf<T> {
        PlacementOf { sin: q[0].sin(), cos: q[0].cos(), p: [q[1], q[2]] }
    }
}

impl PlacementOf<f64> {
    /// The placement of a pose.
    pub fn of(pose: &Pose) -> PlacementOf<f64> {
        PlacementOf::new([pose.theta, pose.p.x, pose.p.y])
    }
}

/// A span over any [`Real`], so that dual numbers carry sensitivities to the attachments and
/// the pose through it: the moving point b = R(θ) b_local + p (Eqs. 4, 14), the length |b − a|
/// (Eq. 3) and the unit vector from a to b (Eqs. 5, 15), at a placement.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SpanOf<T> {
    /// Moving point in the TFS frame \[mm\].
    pub b: [T; 2],
    /// Length |b − a| \[mm\].
    pub length: T,
    /// Unit vector from a to b.
    pub unit: [T; 2],
}

impl<T: Real> SpanOf<T> {
    /// The span from `a` to the TCS point `b_local` at a placement.
    pub fn new(a: [T; 2], b_local: [T; 2], at: &PlacementOf<T>) -> SpanOf<T> {
        let (s, c) = (at.sin, at.cos);
        let b = [c * b_local[0] - s * b_local[1] + at.p[0], s * b_local[0] + c * b_local[1] + at.p[1]];
        let d = [b[0] - a[0], b[1] - a[1]];
        let length = (d[0] * d[0] + d[1] * d[1]).sqrt();
        SpanOf { b, length, unit: [d[0] / length, d[1] / length] }
    }

    /// Load on the TCS of a pull of magnitude `f` toward a, as [`Span::load`].
    pub fn load(&self, f: T) -> [T; 3] {
        let force = [-self.unit[0] * f, -self.unit[1] * f];
        [force[0], force[1], self.b[0] * force[1] - self.b[1] * force[0]]
    }
}

/// The line from the fixed point `a` to the moving point b = R(θ) b_local + p at one pose.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Span {
    /// Moving point in the TFS frame \[mm\].
    pub b: Vector2<f64>,
    /// Its rotated lever R(θ) b_local, so that db/dθ = perp(r).
    r: Vector2<f64>,
    /// Length |b − a| \[mm\].
    pub length: f64,
    /// Unit vector from a to b (Eqs. 5, 15).
    pub unit: Vector2<f64>,
}

impl Span {
    /// The span at a pose, with `rotation` = R(θ) computed once per pose by the caller.
    pub fn new(a: &Vector2<f64>, b_local: &Vector2<f64>, pose: &Pose, rotation: &Matrix2<f64>) -> Span {
        let r = rotation * b_local;
        let b = r + pose.p;
        let d = b - a;
        let length = d.norm();
        Span { b, r, length, unit: d / length }
    }

    /// Load on the TCS (Fx \[N\], Fy \[N\], M [N·mm] about the TFS origin) of a pull of magnitude
    /// `f` toward a: F = −u f (Eqs. 8, 16), M = b × F (Eqs. 9, 18; any point of the line
    /// of action gives the same moment).
    pub fn load(&self, f: f64) -> Vector3<f64> {
        let force = -self.unit * f;
        Vector3::new(force.x, force.y, cross2(&self.b, &force))
    }

    /// Adds d(load)/dq for q = (θ, px, py) to `jac`, with `df_dl` the derivative of the
    /// magnitude in length: db/dq = G = [perp(r), e_x, e_y] and
    /// dF/dq = −((f/l) I + (f' − f/l) u uᵀ) G, dM/dq_j = G_j × F + b × dF_j (Eqs. 9, 18).
    pub(crate) fn add_load_jacobian(&self, f: f64, df_dl: f64, jac: &mut Matrix3<f64>) {
        let (ux, uy) = (self.unit.x, self.unit.y);
        let a = f / self.length;
        let c = df_dl - a;
        // K = a I + c u uᵀ, symmetric.
        let (kxx, kxy, kyy) = (a + c * ux * ux, c * ux * uy, a + c * uy * uy);
        let g0 = perp(&self.r);
        let (gx, gy) = (g0.x, g0.y);
        // dF columns: −K g0, −K e_x, −K e_y.
        let dfx = [-(kxx * gx + kxy * gy), -kxx, -kxy];
        let dfy = [-(kxy * gx + kyy * gy), -kxy, -kyy];
        // G_j × F with F = −u f: f (r·u), −uy f, ux f.
        let g_cross_f = [f * (self.r.x * ux + self.r.y * uy), -uy * f, ux * f];
        for j in 0..3 {
            jac[(0, j)] += dfx[j];
            jac[(1, j)] += dfy[j];
            jac[(2, j)] += g_cross_f[j] + self.b.x * dfy[j] - self.b.y * dfx[j];
        }
    }
}

/// Asserts that `jac` is the Jacobian of `load` at q, against central differences (step 1e-6,
/// tolerance 1e-6 relative): for the tests of every element that adds a load.
#[cfg(test)]
pub(crate) fn assert_jacobian_matches(
    jac: &Matrix3<f64>,
    q: &Vector3<f64>,
    load: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) {
    for j in 0..3 {
        let mut dq = Vector3::zeros();
        dq[j] = 1e-6;
        let fd = (load(&(q + dq)) - load(&(q - dq))) / 2e-6;
        for i in 0..3 {
            assert!(
                (jac[(i, j)] - fd[i]).abs() < 1e-6 * (1.0 + fd[i].abs()),
                "J[{i},{j}] {} vs {}",
                jac[(i, j)],
                fd[i]
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The load at pose q of a pull f(l) = k (l − l0), for central differences.
    fn load_at(q: &Vector3<f64>, a: &Vector2<f64>, b_local: &Vector2<f64>, k: f64, l0: f64) -> Vector3<f64> {
        let pose = Pose::from_q(q);
        let span = Span::new(a, b_local, &pose, &pose.rotation());
        span.load(k * (span.length - l0))
    }

    #[test]
    fn load_jacobian_matches_central_differences() {
        let (a, b_local, k, l0) = (Vector2::new(1.0, 30.0), Vector2::new(-4.0, 2.5), 7.0, 20.0);
        let q = Vector3::new(0.3, 1.2, -0.7);
        let pose = Pose::from_q(&q);
        let span = Span::new(&a, &b_local, &pose, &pose.rotation());
        let mut jac = Matrix3::identity();
        span.add_load_jacobian(k * (span.length - l0), k, &mut jac);
        jac -= Matrix3::identity();
        assert_jacobian_matches(&jac, &q, |q| load_at(q, &a, &b_local, k, l0));
    }
}

//! A central force between a point fixed on the TFS and a point carried by the TCS: the common
//! geometry of a cable (Eqs. 3–5, 8, 9) and of a contact pair (Eqs. 13–16, 18).

use nalgebra::{Matrix2, Matrix2x3, Matrix3, RowVector3, SVector, Vector2, Vector3};

use crate::geometry::pose::{cross2, perp, Pose};

/// Distance between two points of any dimension (Eq. 3).
pub fn distance<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> f64 {
    (b - a).norm()
}

/// Engineering strain of a segment of slack length `slack` (Eq. 7).
pub fn strain<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>, slack: f64) -> f64 {
    (distance(a, b) - slack) / slack
}

/// The line from the fixed point `a` to the moving point b = R(θ) b_local + p at one pose.
#[derive(Clone, Copy, Debug)]
pub struct Span {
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

    /// d(load)/dq for q = (θ, px, py), with `df_dl` the derivative of the magnitude in length.
    pub fn load_jacobian(&self, f: f64, df_dl: f64) -> Matrix3<f64> {
        // db/dq = G = [perp(r), e_x, e_y];  dF/dq = −((f/l) I + (f' − f/l) u uᵀ) G.
        let g = Matrix2x3::from_columns(&[perp(&self.r), Vector2::x(), Vector2::y()]);
        let f_over_l = f / self.length;
        let k = Matrix2::identity() * f_over_l + self.unit * self.unit.transpose() * (df_dl - f_over_l);
        let d_force = -(k * g);
        let force = -self.unit * f;
        let d_moment = RowVector3::from_fn(|_, j| {
            let gj = g.column(j).into_owned();
            let dfj = d_force.column(j).into_owned();
            cross2(&gj, &force) + cross2(&self.b, &dfj)
        });
        Matrix3::from_rows(&[d_force.row(0).into_owned(), d_force.row(1).into_owned(), d_moment])
    }
}

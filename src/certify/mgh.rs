//! The Moré–Garbow–Hillstrom (1981) least-squares test problems, written over [`Real`] so the
//! Jacobians are exact, with their standard starts and published minima.

use nalgebra::DVector;
use serde::Serialize;

use crate::error::Result;
use crate::solver::dual::{AutoDiff, Real, Residuals};
use crate::solver::lm::{minimize, LevenbergMarquardt, LmTermination};

/// One problem: MGH number, name, sizes, start and the minimum it should reach.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Number in Moré, Garbow & Hillstrom (1981).
    pub number: u32,
    /// Its name there.
    pub name: &'static str,
    /// Parameters.
    pub n: usize,
    /// Residuals.
    pub m: usize,
    /// The standard start.
    pub x0: Vec<f64>,
    /// F* = Σ f_i² at the minimum reached from x0 (MGH's convention), as published.
    pub f_star: f64,
    /// A known minimiser, to the published digits, where one is unique.
    pub x_star: Option<Vec<f64>>,
    /// What the row means, e.g. that LM from x0 ends in a published local minimum.
    pub note: &'static str,
}

const BARD_Y: [f64; 15] = [0.14, 0.18, 0.22, 0.25, 0.29, 0.32, 0.35, 0.39, 0.37, 0.58, 0.73, 0.96, 1.34, 2.10, 4.39];
const GAUSSIAN_Y: [f64; 15] = [
    0.0009, 0.0044, 0.0175, 0.0540, 0.1295, 0.2420, 0.3521, 0.3989, 0.3521, 0.2420, 0.1295, 0.0540, 0.0175, 0.0044,
    0.0009,
];
const MEYER_Y: [f64; 16] = [
    34780.0, 28610.0, 23650.0, 19630.0, 16370.0, 13720.0, 11540.0, 9744.0, 8261.0, 7030.0, 6005.0, 5147.0, 4427.0,
    3820.0, 3307.0, 2872.0,
];
const KOWALIK_Y: [f64; 11] = [0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323, 0.0235, 0.0246];
const KOWALIK_U: [f64; 11] = [4.0, 2.0, 1.0, 0.5, 0.25, 0.167, 0.125, 0.1, 0.0833, 0.0714, 0.0625];
const OSBORNE1_Y: [f64; 33] = [
    0.844, 0.908, 0.932, 0.936, 0.925, 0.908, 0.881, 0.850, 0.818, 0.784, 0.751, 0.718, 0.685, 0.658, 0.628, 0.603,
    0.580, 0.558, 0.538, 0.522, 0.506, 0.490, 0.478, 0.467, 0.457, 0.448, 0.438, 0.431, 0.424, 0.420, 0.414, 0.411,
    0.406,
];
const OSBORNE2_Y: [f64; 65] = [
    1.366, 1.191, 1.112, 1.013, 0.991, 0.885, 0.831, 0.847, 0.786, 0.725, 0.746, 0.679, 0.608, 0.655, 0.616, 0.606,
    0.602, 0.626, 0.651, 0.724, 0.649, 0.649, 0.694, 0.644, 0.624, 0.661, 0.612, 0.558, 0.533, 0.495, 0.500, 0.423,
    0.395, 0.375, 0.372, 0.391, 0.396, 0.405, 0.428, 0.429, 0.523, 0.562, 0.607, 0.653, 0.672, 0.708, 0.633, 0.668,
    0.645, 0.632, 0.591, 0.559, 0.597, 0.625, 0.739, 0.710, 0.729, 0.720, 0.636, 0.581, 0.428, 0.292, 0.162, 0.098,
    0.054,
];

impl Residuals for Problem {
    fn n_params(&self) -> usize {
        self.n
    }
    fn n_residuals(&self) -> usize {
        self.m
    }
    fn eval<T: Real>(&self, x: &[T], f: &mut [T]) {
        let c = T::c;
        match self.number {
            1 => {
                f[0] = (x[1] - x[0] * x[0]) * 10.0;
                f[1] = c(1.0) - x[0];
            }
            2 => {
                f[0] = x[0] - 13.0 + ((c(5.0) - x[1]) * x[1] - 2.0) * x[1];
                f[1] = x[0] - 29.0 + ((x[1] + 1.0) * x[1] - 14.0) * x[1];
            }
            3 => {
                f[0] = x[0] * x[1] * 1e4 - 1.0;
                f[1] = (-x[0]).exp() + (-x[1]).exp() - 1.0001;
            }
            4 => {
                f[0] = x[0] - 1e6;
                f[1] = x[1] - 2e-6;
                f[2] = x[0] * x[1] - 2.0;
            }
            5 => {
                let y = [1.5, 2.25, 2.625];
                for i in 0..3 {
                    f[i] = c(y[i]) - x[0] * (c(1.0) - x[1].powi(i as i32 + 1));
                }
            }
            6 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let k = (i + 1) as f64;
                    *fi = c(2.0 + 2.0 * k) - ((x[0] * k).exp() + (x[1] * k).exp());
                }
            }
            7 => {
                let tp = 2.0 * std::f64::consts::PI;
                let theta = if x[0].value() > 0.0 {
                    (x[1] / x[0]).atan() / tp
                } else if x[0].value() < 0.0 {
                    (x[1] / x[0]).atan() / tp + 0.5
                } else {
                    c(0.25f64.copysign(x[1].value()))
                };
                f[0] = (x[2] - theta * 10.0) * 10.0;
                f[1] = ((x[0] * x[0] + x[1] * x[1]).sqrt() - 1.0) * 10.0;
                f[2] = x[2];
            }
            8 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let (u, v) = ((i + 1) as f64, (15 - i) as f64);
                    *fi = c(BARD_Y[i]) - (x[0] + c(u) / (x[1] * v + x[2] * u.min(v)));
                }
            }
            9 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = (7.0 - i as f64) / 2.0;
                    let d = c(t) - x[2];
                    *fi = x[0] * (-(x[1] * d * d) / 2.0).exp() - GAUSSIAN_Y[i];
                }
            }
            10 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = 45.0 + 5.0 * (i + 1) as f64;
                    *fi = x[0] * (x[1] / (x[2] + t)).exp() - MEYER_Y[i];
                }
            }
            12 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = 0.1 * (i + 1) as f64;
                    *fi = (x[0] * -t).exp() - (x[1] * -t).exp() - x[2] * ((-t).exp() - (-10.0 * t).exp());
                }
            }
            13 => {
                f[0] = x[0] + x[1] * 10.0;
                f[1] = (x[2] - x[3]) * 5f64.sqrt();
                f[2] = (x[1] - x[2] * 2.0).powi(2);
                f[3] = (x[0] - x[3]).powi(2) * 10f64.sqrt();
            }
            14 => {
                f[0] = (x[1] - x[0] * x[0]) * 10.0;
                f[1] = c(1.0) - x[0];
                f[2] = (x[3] - x[2] * x[2]) * 90f64.sqrt();
                f[3] = c(1.0) - x[2];
                f[4] = (x[1] + x[3] - 2.0) * 10f64.sqrt();
                f[5] = (x[1] - x[3]) / 10f64.sqrt();
            }
            15 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let u = KOWALIK_U[i];
                    *fi = c(KOWALIK_Y[i]) - x[0] * (x[1] * u + u * u) / (x[2] * u + x[3] + u * u);
                }
            }
            16 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = (i + 1) as f64 / 5.0;
                    let a = x[0] + x[1] * t - t.exp();
                    let b = x[2] + x[3] * t.sin() - t.cos();
                    *fi = a * a + b * b;
                }
            }
            17 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = 10.0 * i as f64;
                    *fi = c(OSBORNE1_Y[i]) - (x[0] + x[1] * (x[3] * -t).exp() + x[2] * (x[4] * -t).exp());
                }
            }
            18 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = 0.1 * (i + 1) as f64;
                    let y = (-t).exp() - 5.0 * (-10.0 * t).exp() + 3.0 * (-4.0 * t).exp();
                    *fi = x[2] * (x[0] * -t).exp() - x[3] * (x[1] * -t).exp() + x[5] * (x[4] * -t).exp() - y;
                }
            }
            19 => {
                for (i, fi) in f.iter_mut().enumerate() {
                    let t = i as f64 / 10.0;
                    let g = |h: T, w: T, mu: T| {
                        let d = c(t) - mu;
                        h * (-(d * d * w)).exp()
                    };
                    *fi = c(OSBORNE2_Y[i])
                        - (x[0] * (x[4] * -t).exp() + g(x[1], x[5], x[8]) + g(x[2], x[6], x[9]) + g(x[3], x[7], x[10]));
                }
            }
            20 => {
                for (i, fi) in f.iter_mut().enumerate().take(29) {
                    let t = (i + 1) as f64 / 29.0;
                    let s1 = x
                        .iter()
                        .enumerate()
                        .skip(1)
                        .fold(c(0.0), |acc, (j, &xj)| acc + xj * (j as f64 * t.powi(j as i32 - 1)));
                    let s2 = x.iter().enumerate().fold(c(0.0), |acc, (j, &xj)| acc + xj * t.powi(j as i32));
                    *fi = s1 - s2 * s2 - 1.0;
                }
                f[29] = x[0];
                f[30] = x[1] - x[0] * x[0] - 1.0;
            }
            // Problems are made only by problems() below, from the numbers matched above.
            other => unreachable!("MGH problem #{other} is not encoded"),
        }
    }
}

/// The problems of shared/mgh, with the minima published by MGH 1981.
pub fn problems() -> Vec<Problem> {
    let p = |number, name, n, m, x0: &[f64], f_star, x_star: Option<&[f64]>, note| Problem {
        number,
        name,
        n,
        m,
        x0: x0.to_vec(),
        f_star,
        x_star: x_star.map(|x| x.to_vec()),
        note,
    };
    vec![
        p(1, "Rosenbrock", 2, 2, &[-1.2, 1.0], 0.0, Some(&[1.0, 1.0]), ""),
        p(
            2,
            "Freudenstein-Roth",
            2,
            2,
            &[0.5, -2.0],
            48.9842,
            Some(&[11.4128, -0.896805]),
            "local minimum, as MINPACK from x0",
        ),
        p(3, "Powell badly scaled", 2, 2, &[0.0, 1.0], 0.0, Some(&[1.098159e-5, 9.106147]), ""),
        p(4, "Brown badly scaled", 2, 3, &[1.0, 1.0], 0.0, Some(&[1e6, 2e-6]), ""),
        p(5, "Beale", 2, 3, &[1.0, 1.0], 0.0, Some(&[3.0, 0.5]), ""),
        p(6, "Jennrich-Sampson m=10", 2, 10, &[0.3, 0.4], 124.362, Some(&[0.257825, 0.257825]), ""),
        p(7, "Helical valley", 3, 3, &[-1.0, 0.0, 0.0], 0.0, Some(&[1.0, 0.0, 0.0]), ""),
        p(8, "Bard", 3, 15, &[1.0, 1.0, 1.0], 8.21487e-3, Some(&[0.0824106, 1.13304, 2.34370]), ""),
        p(9, "Gaussian", 3, 15, &[0.4, 1.0, 0.0], 1.12793e-8, Some(&[0.398956, 1.00002, 0.0]), ""),
        p(10, "Meyer", 3, 16, &[0.02, 4000.0, 250.0], 87.9458, Some(&[0.00560964, 6181.35, 345.224]), ""),
        p(12, "Box 3-D m=10", 3, 10, &[0.0, 10.0, 20.0], 0.0, None, "minima (1,10,1), (10,1,-1), x1 = x2 with x3 = 0"),
        p(
            13,
            "Powell singular",
            4,
            4,
            &[3.0, -1.0, 0.0, 1.0],
            0.0,
            Some(&[0.0; 4]),
            "singular Jacobian at the minimum",
        ),
        p(14, "Wood", 4, 6, &[-3.0, -1.0, -3.0, -1.0], 0.0, Some(&[1.0; 4]), ""),
        p(
            15,
            "Kowalik-Osborne",
            4,
            11,
            &[0.25, 0.39, 0.415, 0.39],
            3.07505e-4,
            Some(&[0.192807, 0.191282, 0.123057, 0.136062]),
            "",
        ),
        p(
            16,
            "Brown-Dennis m=20",
            4,
            20,
            &[25.0, 5.0, -5.0, -1.0],
            85822.2,
            Some(&[-11.5944, 13.2036, -0.403440, 0.236779]),
            "",
        ),
        p(
            17,
            "Osborne 1",
            5,
            33,
            &[0.5, 1.5, -1.0, 0.01, 0.02],
            5.46489e-5,
            Some(&[0.375410, 1.93585, -1.46469, 0.0128675, 0.0221227]),
            "",
        ),
        p(
            18,
            "Biggs EXP6 m=13",
            6,
            13,
            &[1.0, 2.0, 1.0, 1.0, 1.0, 1.0],
            0.0,
            None,
            "global 0 (MGH list the local 5.65565e-3)",
        ),
        p(
            19,
            "Osborne 2",
            11,
            65,
            &[1.3, 0.65, 0.65, 0.7, 0.6, 3.0, 5.0, 7.0, 2.0, 4.5, 5.5],
            4.01377e-2,
            Some(&[
                1.30998, 0.431554, 0.633662, 0.599431, 0.754183, 0.904289, 1.36581, 4.82370, 2.39869, 4.56887, 5.67534,
            ]),
            "",
        ),
        p(
            20,
            "Watson n=6",
            6,
            31,
            &[0.0; 6],
            2.28767e-3,
            Some(&[-0.0157250, 1.01243, -0.232992, 1.26043, -1.51373, 0.992996]),
            "",
        ),
        p(20, "Watson n=9", 9, 31, &[0.0; 9], 1.39976e-6, None, ""),
        p(20, "Watson n=12", 12, 31, &[0.0; 12], 4.72238e-10, None, ""),
    ]
}

/// Where F* = 0, the run counts as reaching it below this F.
pub(crate) const ZERO_F: f64 = 1e-20;

/// The outcome of one problem from its standard start.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct MghRow {
    /// Number of the problem.
    pub number: u32,
    /// Its name.
    pub name: String,
    /// LM iterations.
    pub iterations: u64,
    /// Residual evaluations.
    pub evaluations: u64,
    /// ‖f‖² reached.
    pub f: f64,
    /// The known minimum of ‖f‖².
    pub f_star: f64,
    /// LRE of F against the published F* (which has about 6 digits), None where F* = 0.
    pub lre_f: Option<f64>,
    /// Min LRE of x against the published minimiser (about 6 digits), where one is given.
    pub min_lre_x: Option<f64>,
    /// Whether the known minimum was reached.
    pub reached: bool,
    /// Why LM stopped.
    pub termination: LmTermination,
    /// What the problem's literature says of this start.
    pub note: String,
}

/// Solves one problem from x0 and compares with its published minimum.
pub fn certify(problem: &Problem, solver: LevenbergMarquardt) -> Result<MghRow> {
    let x0 = DVector::from_vec(problem.x0.clone());
    let r = minimize(AutoDiff(problem.clone()), x0, solver, 100_000)
        .map_err(|e| e.within(format!("MGH #{} {}", problem.number, problem.name)))?;
    let lre = super::nist::lre;
    let lre_f = (problem.f_star > 0.0).then(|| lre(r.rss, problem.f_star));
    let min_lre_x = problem.x_star.as_ref().map(|xs| {
        r.x.iter()
            .zip(xs)
            .map(|(x, s)| if *s == 0.0 { lre(x.abs() + 1.0, 1.0) } else { lre(*x, *s) })
            .fold(11.0, f64::min)
    });
    // Published F* carry about 6 significant digits.
    let reached = match lre_f {
        Some(l) => l >= 5.0,
        None => r.rss < ZERO_F,
    };
    Ok(MghRow {
        number: problem.number,
        name: problem.name.to_string(),
        iterations: r.iterations,
        evaluations: r.evaluations,
        f: r.rss,
        f_star: problem.f_star,
        lre_f,
        min_lre_x,
        reached,
        termination: r.termination,
        note: problem.note.to_string(),
    })
}

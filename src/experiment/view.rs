//! One read-side view of a sweep, which both models' sweeps implement: the prescribed values,
//! whether each step was accepted (and why not), whether it is unstable, and at an accepted step
//! the anatomical angles, the translation, each ligament's force, strain and length and each
//! contact pair's force. Outputs, summaries, failure reports, batch rows and tables read a
//! sweep through it, whichever model made it.

use std::fmt;

use super::spatial::SpatialCase;
use super::SimulationResult;
use crate::equilibrium::{unstable, FailureReason, Method};
use crate::model::span::PlacementOf;
use crate::spatial::pose::anatomical_deg;
use crate::statics::model::{paper_angle_deg, PlanarModel};
use crate::statics::sweep::{Control, Sweep};

/// A sweep's name in outputs: a planar simulation's (`sim2`) or a spatial case's
/// (`spatial.inversion_pf0_ATF`, as in spatial/NAME.csv).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum SweepName {
    /// A `[[simulation]]`.
    Planar(String),
    /// An expanded `[[spatial]]` case.
    Spatial(String),
}

impl SweepName {
    /// The sweep a name in a file means: `spatial.CASE` a spatial case, anything else a
    /// planar simulation.
    pub fn named(name: &str) -> SweepName {
        match name.strip_prefix("spatial.") {
            Some(case) => SweepName::Spatial(case.to_string()),
            None => SweepName::Planar(name.to_string()),
        }
    }
}

impl fmt::Display for SweepName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepName::Planar(n) => write!(f, "{n}"),
            SweepName::Spatial(n) => write!(f, "spatial.{n}"),
        }
    }
}

/// What is read at an accepted step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// An anatomical angle \[deg\]: 0 plantarflexion (the paper's θ), 1 inversion, 2 internal
    /// rotation (0 in the planar model).
    Angle(usize),
    /// The TCS origin's translation \[mm\] along x, y, z (z is 0 in the planar model).
    Translation(usize),
    /// The applied moment along the sweep's moment direction [N·m], its reaction included
    /// (under angle control, the moment that holds the angle).
    Moment,
    /// Ligament l's force \[N\] (l among the sweep's ligaments).
    Force(usize),
    /// Ligament l's strain.
    Strain(usize),
    /// Ligament l's length \[mm\].
    Length(usize),
    /// Contact pair c's force \[N\].
    ContactForce(usize),
    /// Contact pair c's penetration δ \[mm\] (Eq. 13; negative is a gap).
    Penetration(usize),
    /// The magnitude of the contact pairs' summed force \[N\].
    ContactTotal,
}

/// A sweep, read: what both models' sweeps say of their steps.
pub trait SweepView {
    /// Its name in outputs.
    fn name(&self) -> SweepName;
    /// What it prescribes: loads (moments or forces) or angles.
    fn control(&self) -> Control;
    /// The unit of the prescribed values.
    fn unit(&self) -> &'static str;
    /// Steps.
    fn len(&self) -> usize;
    /// Whether it has no step.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The value prescribed at step k.
    fn prescribed(&self, k: usize) -> f64;
    /// Whether step k's equilibrium was accepted.
    fn accepted(&self, k: usize) -> bool;
    /// Why step k was not accepted.
    fn reason(&self, k: usize) -> Option<FailureReason>;
    /// |ΣF| + |ΣM| at step k.
    fn residual(&self, k: usize) -> f64;
    /// How step k was solved.
    fn method(&self, k: usize) -> Method;
    /// Newton (or pseudo-time) iterations and model evaluations of step k.
    fn cost(&self, k: usize) -> (u32, u32);
    /// The smallest eigenvalue of step k's symmetric stiffness (on the free coordinates) and the
    /// stiffness's Frobenius norm, for an accepted step.
    fn eigen(&self, k: usize) -> Option<(f64, f64)>;
    /// The names of its ligaments (those not cut), in atlas order.
    fn ligaments(&self) -> Vec<&str>;
    /// The names of its contact pairs.
    fn contacts(&self) -> Vec<&str>;
    /// A quantity at step k; None where the step was not accepted.
    fn read(&self, k: usize, q: Quantity) -> Option<f64>;

    /// Whether step k is an unstable equilibrium ([`crate::equilibrium::unstable`]: a direction
    /// of negative stiffness beyond rounding, relative to the stiffness's norm).
    fn unstable(&self, k: usize) -> bool {
        self.eigen(k).is_some_and(|(min, norm)| unstable(min, norm))
    }

    /// Whether no step is unaccepted.
    fn whole(&self) -> bool {
        (0..self.len()).all(|k| self.accepted(k))
    }

    /// The index of a ligament by name.
    fn ligament(&self, name: &str) -> Option<usize> {
        self.ligaments().iter().position(|l| *l == name)
    }

    /// The index of a contact pair by name.
    fn contact(&self, name: &str) -> Option<usize> {
        self.contacts().iter().position(|c| *c == name)
    }
}

/// One step not accepted.
#[derive(Clone, Debug, PartialEq)]
pub struct StepFailure {
    /// The sweep.
    pub sweep: SweepName,
    /// The value prescribed.
    pub prescribed: f64,
    /// Its unit.
    pub unit: &'static str,
    /// Why the step was not accepted.
    pub reason: FailureReason,
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at {:?} {}: {}", self.sweep, self.prescribed, self.unit, self.reason)
    }
}

/// The steps of a sweep not accepted, in order.
pub fn failures(view: &dyn SweepView) -> Vec<StepFailure> {
    (0..view.len())
        .filter(|&k| !view.accepted(k))
        .map(|k| StepFailure {
            sweep: view.name(),
            prescribed: view.prescribed(k),
            unit: view.unit(),
            reason: view.reason(k).unwrap_or(FailureReason::Unreached),
        })
        .collect()
}

/// Why a value cannot be read at a point of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub enum Unread {
    /// The point lies outside the sweep's prescribed values.
    Outside,
    /// A step around it was not accepted.
    NotAccepted(f64),
    /// A step around it is an unstable equilibrium.
    Unstable(f64),
}

impl fmt::Display for Unread {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unread::Outside => write!(f, "it lies outside the sweep's values"),
            Unread::NotAccepted(at) => write!(f, "the step at {at} was not accepted"),
            Unread::Unstable(at) => write!(f, "the equilibrium at {at} is unstable"),
        }
    }
}

/// Two steps k0, k1 whose keys (values of the sweep, or of a result) k_0 ≤ x ≤ k_1 bracket a
/// point: what a value at the point is interpolated between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    /// The steps.
    pub steps: [usize; 2],
    /// Their keys.
    pub keys: [f64; 2],
}

impl Bracket {
    /// The weight of the second step at x.
    pub fn weight(&self, x: f64) -> f64 {
        let [a, b] = self.keys;
        if b == a {
            0.0
        } else {
            (x - a) / (b - a)
        }
    }

    /// v0 + (v1 − v0)(x − k0)/(k1 − k0), the value between the two steps' (v0 where the keys
    /// are equal).
    pub(crate) fn lerp(&self, x: f64, v0: f64, v1: f64) -> f64 {
        let [a, b] = self.keys;
        if b == a {
            v0
        } else {
            v0 + (v1 - v0) * (x - a) / (b - a)
        }
    }
}

/// The two steps whose prescribed values bracket `x`, refused where either was not accepted or
/// is unstable: an output at a point reads only equilibria a joint holds.
pub fn bracket(view: &dyn SweepView, x: f64) -> Result<Bracket, Unread> {
    let k = (0..view.len().saturating_sub(1))
        .find(|&k| {
            let (a, b) = (view.prescribed(k), view.prescribed(k + 1));
            a.min(b) <= x && x <= a.max(b)
        })
        .ok_or(Unread::Outside)?;
    for j in [k, k + 1] {
        if !view.accepted(j) {
            return Err(Unread::NotAccepted(view.prescribed(j)));
        }
        if view.unstable(j) {
            return Err(Unread::Unstable(view.prescribed(j)));
        }
    }
    Ok(Bracket { steps: [k, k + 1], keys: [view.prescribed(k), view.prescribed(k + 1)] })
}

/// The accepted steps whose equilibrium is unstable, by their prescribed values.
pub(crate) fn unstable_values(view: &dyn SweepView) -> Vec<f64> {
    (0..view.len()).filter(|&k| view.accepted(k) && view.unstable(k)).map(|k| view.prescribed(k)).collect()
}

/// The step of the largest value of a quantity over `steps` (the first of equals) and the value;
/// None without a step.
pub(crate) fn argmax(view: &dyn SweepView, steps: impl Iterator<Item = usize>, q: Quantity) -> Option<(usize, f64)> {
    steps.filter_map(|k| view.read(k, q).map(|v| (k, v))).fold(None, |best, (k, v)| match best {
        Some((_, b)) if v <= b => best,
        _ => Some((k, v)),
    })
}

/// A planar sweep, the model it ran on and its name: what the planar view reads, from a run's
/// simulation or from a sweep of its own (`talus sweep`, `talus.sweep`).
pub(crate) trait PlanarParts {
    /// The sweep's name.
    fn planar_name(&self) -> &str;
    /// The model swept.
    fn planar_model(&self) -> &PlanarModel;
    /// Its points.
    fn planar_sweep(&self) -> &Sweep;
}

impl PlanarParts for SimulationResult {
    fn planar_name(&self) -> &str {
        &self.spec.name
    }
    fn planar_model(&self) -> &PlanarModel {
        &self.model
    }
    fn planar_sweep(&self) -> &Sweep {
        &self.sweep
    }
}

/// A planar sweep with its model, under a name.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlanarSweep<'a> {
    /// Its name.
    pub name: &'a str,
    /// The model swept.
    pub model: &'a PlanarModel,
    /// Its points.
    pub sweep: &'a Sweep,
}

impl PlanarParts for PlanarSweep<'_> {
    fn planar_name(&self) -> &str {
        self.name
    }
    fn planar_model(&self) -> &PlanarModel {
        self.model
    }
    fn planar_sweep(&self) -> &Sweep {
        self.sweep
    }
}

impl<T: PlanarParts> SweepView for T {
    fn name(&self) -> SweepName {
        SweepName::Planar(self.planar_name().to_string())
    }

    fn control(&self) -> Control {
        self.planar_sweep().control
    }

    fn unit(&self) -> &'static str {
        self.planar_sweep().control.unit()
    }

    fn len(&self) -> usize {
        self.planar_sweep().points.len()
    }

    fn prescribed(&self, k: usize) -> f64 {
        self.planar_sweep().points[k].prescribed
    }

    fn accepted(&self, k: usize) -> bool {
        self.planar_sweep().points[k].accepted
    }

    fn reason(&self, k: usize) -> Option<FailureReason> {
        self.planar_sweep().points[k].reason
    }

    fn residual(&self, k: usize) -> f64 {
        self.planar_sweep().points[k].residual_l1
    }

    fn method(&self, k: usize) -> Method {
        self.planar_sweep().points[k].method
    }

    fn cost(&self, k: usize) -> (u32, u32) {
        let p = &self.planar_sweep().points[k];
        (p.iterations, p.evaluations)
    }

    /// Under angle control the rig holds θ: the stiffness of the translations alone, which the
    /// balance at a fixed θ makes positive semidefinite.
    fn eigen(&self, k: usize) -> Option<(f64, f64)> {
        let s = self.planar_sweep().points[k].stiffness?;
        if self.planar_sweep().control == Control::Angle {
            let t = s.fixed_view::<2, 2>(1, 1).into_owned();
            return Some((t.symmetric_eigenvalues().min(), t.norm()));
        }
        Some((crate::statics::stability::smallest_eigenvalue(&s), s.norm()))
    }

    fn ligaments(&self) -> Vec<&str> {
        self.planar_model().cables.iter().map(|c| c.name.as_str()).collect()
    }

    fn contacts(&self) -> Vec<&str> {
        self.planar_model().contacts.iter().map(|c| c.name.as_str()).collect()
    }

    fn read(&self, k: usize, q: Quantity) -> Option<f64> {
        let p = self.planar_sweep().points.get(k).filter(|p| p.accepted)?;
        // Only the element read is placed: a study reading one ligament computes that one.
        let at = || PlacementOf::new([p.q[0], p.q[1], p.q[2]]);
        Some(match q {
            // A prescribed angle is read exactly as given.
            Quantity::Angle(0) if self.planar_sweep().control == Control::Angle => p.prescribed,
            Quantity::Angle(0) => paper_angle_deg(p.q[0]),
            Quantity::Angle(_) | Quantity::Translation(2) => 0.0,
            Quantity::Translation(i) => p.q[i + 1],
            Quantity::Moment => p.m_ext_nm,
            Quantity::Force(l) => self.planar_model().cables.get(l)?.state(&at()).force,
            Quantity::Strain(l) => self.planar_model().cables.get(l)?.state(&at()).strain,
            Quantity::Length(l) => self.planar_model().cables.get(l)?.state(&at()).length,
            Quantity::ContactForce(c) => self.planar_model().contacts.get(c)?.state(&at()).force,
            Quantity::Penetration(c) => self.planar_model().contacts.get(c)?.state(&at()).penetration,
            Quantity::ContactTotal => self.planar_model().contact_force(&at()),
        })
    }
}

impl SweepView for SpatialCase {
    fn name(&self) -> SweepName {
        SweepName::Spatial(self.name.clone())
    }

    fn control(&self) -> Control {
        match self.load.direction.kind {
            super::load::LoadKind::Moment => Control::Moment,
            super::load::LoadKind::Force => Control::Force,
        }
    }

    fn unit(&self) -> &'static str {
        self.load.unit()
    }

    fn len(&self) -> usize {
        self.sweep.points.len()
    }

    fn prescribed(&self, k: usize) -> f64 {
        self.sweep.points[k].prescribed
    }

    fn accepted(&self, k: usize) -> bool {
        self.sweep.points[k].accepted
    }

    fn reason(&self, k: usize) -> Option<FailureReason> {
        self.sweep.points[k].reason
    }

    fn residual(&self, k: usize) -> f64 {
        self.sweep.points[k].residual_l1
    }

    fn method(&self, k: usize) -> Method {
        self.sweep.points[k].method
    }

    fn cost(&self, k: usize) -> (u32, u32) {
        let p = &self.sweep.points[k];
        (p.iterations, p.evaluations)
    }

    fn eigen(&self, k: usize) -> Option<(f64, f64)> {
        let p = &self.sweep.points[k];
        let (min, _) = self.sweep.stability(p)?;
        Some((min, p.stiffness?.norm()))
    }

    fn ligaments(&self) -> Vec<&str> {
        self.model.cables.iter().map(|c| c.name.as_str()).collect()
    }

    fn contacts(&self) -> Vec<&str> {
        self.model.contacts.iter().map(|c| c.name.as_str()).collect()
    }

    fn read(&self, k: usize, q: Quantity) -> Option<f64> {
        let p = self.sweep.points.get(k)?;
        let pose = p.pose()?;
        let (r, t) = (pose.matrix(), pose.translation);
        Some(match q {
            // A prescribed plantarflexion is read exactly as given.
            Quantity::Angle(0) if self.plantarflexion_deg.is_some() => self.plantarflexion_deg?,
            Quantity::Angle(i) => *anatomical_deg(&pose, self.left).get(i)?,
            Quantity::Translation(i) => *t.as_slice().get(i)?,
            Quantity::Moment => match self.load.direction.kind {
                super::load::LoadKind::Moment => p.load.moment.dot(&self.load.direction.unit) / 1000.0,
                super::load::LoadKind::Force => return None,
            },
            Quantity::Force(l) => (l < self.model.cables.len()).then(|| self.model.cable_state(l, &r, &t).force)?,
            Quantity::Strain(l) => (l < self.model.cables.len()).then(|| self.model.cable_state(l, &r, &t).strain)?,
            Quantity::Length(l) => (l < self.model.cables.len()).then(|| self.model.cable_state(l, &r, &t).length)?,
            Quantity::ContactForce(c) => {
                (c < self.model.contacts.len()).then(|| self.model.contact_state(c, &r, &t).force)?
            }
            Quantity::Penetration(c) => {
                (c < self.model.contacts.len()).then(|| self.model.contact_state(c, &r, &t).penetration)?
            }
            Quantity::ContactTotal => (0..self.model.contacts.len())
                .map(|c| self.model.contact_state(c, &r, &t).vector)
                .sum::<nalgebra::Vector3<f64>>()
                .norm(),
        })
    }
}

//! The planar model assembled: cables and contact pairs, and the equilibrium residual of
//! Eq. (19) with its analytic Jacobian in q = (θ, px, py).

use nalgebra::{Matrix3, Vector3};

use crate::geometry::atlas::{sagittal, Atlas};
use crate::geometry::pose::Pose;
use crate::model::cable::{Cable, CableState};
use crate::model::contact::{Contact, ContactState};
use crate::model::law::Law;

/// External moment about z [N·mm] for a moment in the paper's sense [N·m]: positive is
/// plantarflexion, which in this frame (z lateral) is a negative rotation about z.
pub fn external_moment_nmm(m_ext_nm: f64) -> f64 {
    -1000.0 * m_ext_nm
}

/// The paper's angle [deg] (plantarflexion positive) from θ [rad] about z.
pub fn paper_angle_deg(theta: f64) -> f64 {
    -theta.to_degrees()
}

/// Two rigid segments joined by cables and Hertzian contact pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarModel {
    pub cables: Vec<Cable>,
    pub contacts: Vec<Contact>,
}

/// Everything the model does at one pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelState {
    pub cables: Vec<CableState>,
    pub contacts: Vec<ContactState>,
}

impl ModelState {
    /// Magnitude of the summed contact force of all pairs [N].
    pub fn contact_force(&self) -> f64 {
        self.contacts.iter().map(|c| c.load.xy()).sum::<nalgebra::Vector2<f64>>().norm()
    }
}

impl PlanarModel {
    /// The atlas projected on the sagittal plane, with planar [A, B] per ligament.
    pub fn new(atlas: &Atlas, law: Law, params: &[[f64; 2]]) -> PlanarModel {
        assert_eq!(params.len(), atlas.ligaments.len(), "one [A, B] per ligament");
        let cables = atlas
            .ligaments
            .iter()
            .zip(params)
            .map(|(l, p)| Cable::new(&l.name, sagittal(&l.tfs), sagittal(&l.tcs), law, *p))
            .collect();
        let contacts = atlas
            .contacts
            .iter()
            .map(|c| {
                Contact::new(
                    &c.name,
                    sagittal(&c.tfs_center),
                    sagittal(&c.tcs_center),
                    c.tfs_radius,
                    c.tcs_radius,
                    c.e,
                    c.nu,
                )
            })
            .collect();
        PlanarModel { cables, contacts }
    }

    /// Residual loads (ΣFx [N], ΣFy [N], ΣM [N·mm]) on the TCS under an external moment [N·m],
    /// and their Jacobian in q (Eq. 19), in one pass.
    pub fn residual_and_jacobian(&self, q: &Vector3<f64>, m_ext_nm: f64) -> (Vector3<f64>, Matrix3<f64>) {
        let pose = Pose::from_q(q);
        let rotation = pose.rotation();
        let mut load = Vector3::new(0.0, 0.0, external_moment_nmm(m_ext_nm));
        let mut jac = Matrix3::zeros();
        for c in &self.cables {
            c.accumulate(&pose, &rotation, &mut load, &mut jac);
        }
        for c in &self.contacts {
            c.accumulate(&pose, &rotation, &mut load, &mut jac);
        }
        (load, jac)
    }

    /// Residual loads only (Eq. 19).
    pub fn residual(&self, q: &Vector3<f64>, m_ext_nm: f64) -> Vector3<f64> {
        self.residual_and_jacobian(q, m_ext_nm).0
    }

    /// Per-element state at q, for reports.
    pub fn state(&self, q: &Vector3<f64>) -> ModelState {
        let pose = Pose::from_q(q);
        ModelState {
            cables: self.cables.iter().map(|c| c.state(&pose)).collect(),
            contacts: self.contacts.iter().map(|c| c.state(&pose)).collect(),
        }
    }
}

/// The acceptance measure of the paper: |ΣFx| + |ΣFy| + |ΣM|.
pub fn residual_l1(r: &Vector3<f64>) -> f64 {
    r.abs().sum()
}

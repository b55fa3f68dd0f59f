//! The planar model assembled: cables and contact pairs, and the equilibrium residual of
//! Eq. (19) with its analytic Jacobian in q = (θ, px, py).

use nalgebra::{Matrix3, Vector3};

use std::path::Path;

use crate::calibration::fitted::FittedModel;
use crate::error::{Error, Result};
use crate::geometry::atlas::{sagittal, Atlas};
use crate::geometry::pose::Pose;
use crate::model::cable::{Cable, CableState};
use crate::model::contact::{Contact, ContactState};
use crate::model::law::Law;
use crate::model::span::PlacementOf;

/// External moment about z [N·mm] for a moment in the paper's sense [N·m]: positive is
/// plantarflexion, which in this frame (z lateral) is a negative rotation about z.
pub fn external_moment_nmm(m_ext_nm: f64) -> f64 {
    -1000.0 * m_ext_nm
}

/// The paper's angle \[deg\] (plantarflexion positive) from θ \[rad\] about z.
pub fn paper_angle_deg(theta: f64) -> f64 {
    // `+ 0.0` turns −0 into 0, so the neutral pose prints as 0.
    -theta.to_degrees() + 0.0
}

/// Two rigid segments joined by cables and Hertzian contact pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarModel {
    /// One cable per ligament, in atlas order.
    pub cables: Vec<Cable>,
    /// The Hertz pairs.
    pub contacts: Vec<Contact>,
}

/// Everything the model does at one pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelState {
    /// Per cable.
    pub cables: Vec<CableState>,
    /// Per contact pair.
    pub contacts: Vec<ContactState>,
}

impl ModelState {
    /// Magnitude of the summed contact force of all pairs \[N\].
    pub fn contact_force(&self) -> f64 {
        summed_force(self.contacts.iter().map(|c| c.load))
    }
}

/// Magnitude of the sum of in-plane loads (Fx, Fy, M) \[N\].
fn summed_force(loads: impl Iterator<Item = Vector3<f64>>) -> f64 {
    loads.map(|l| l.xy()).sum::<nalgebra::Vector2<f64>>().norm()
}

impl PlanarModel {
    /// The atlas projected on the sagittal plane, with planar [A, B] per ligament. Err if the
    /// atlas is invalid or `params` does not give one finite, positive [A, B] per ligament.
    pub fn new(atlas: &Atlas, law: Law, params: &[[f64; 2]]) -> Result<PlanarModel> {
        atlas.validate(Path::new("PlanarModel::new"))?;
        if params.len() != atlas.ligaments.len() {
            return Err(Error::invalid(
                "PlanarModel::new",
                "params",
                "len",
                params.len().to_string(),
                &format!("one [A, B] per ligament: the atlas has {}", atlas.ligaments.len()),
            ));
        }
        let cables = atlas
            .ligaments
            .iter()
            .zip(params)
            .map(|(l, p)| {
                Ok(Cable::new(&l.name, sagittal(&l.tfs), sagittal(&l.tcs), law, *p)?
                    .with_reference_strain(l.reference_strain))
            })
            .collect::<Result<_>>()?;
        Ok(PlanarModel { cables, contacts: contacts(atlas)? })
    }

    /// The model a calibration stands in for: the same planar motion and contact pairs, with
    /// each ligament as its 3D cable at its literature (A, B), pulling with the sagittal
    /// projection of its 3D force. Its sweeps measure the planar reduction's error.
    pub fn parent(atlas: &Atlas, law: Law) -> Result<PlanarModel> {
        atlas.validate(Path::new("PlanarModel::parent"))?;
        let cables = atlas
            .ligaments
            .iter()
            .map(|l| {
                Ok(Cable::spatial(&l.name, &l.tfs, &l.tcs, law, [l.a, l.b])?.with_reference_strain(l.reference_strain))
            })
            .collect::<Result<_>>()?;
        Ok(PlanarModel { cables, contacts: contacts(atlas)? })
    }

    /// The planar model of a calibration, with its fitted stiffness.
    pub fn from_fitted(fitted: &FittedModel) -> Result<PlanarModel> {
        let params: Vec<[f64; 2]> = fitted.fits().iter().map(|l| [l.a, l.b]).collect();
        PlanarModel::new(fitted.atlas(), fitted.law(), &params)
    }

    /// Residual loads (ΣFx \[N\], ΣFy \[N\], ΣM [N·mm]) on the TCS under an external moment [N·m],
    /// and their Jacobian in q (Eq. 19), in one pass. A cable exactly at slack contributes the
    /// stiffness of loading out of slack, which lets Newton leave neutral.
    pub fn residual_and_jacobian(&self, q: &Vector3<f64>, m_ext_nm: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.assemble(q, m_ext_nm, true)
    }

    #[inline]
    fn assemble(&self, q: &Vector3<f64>, m_ext_nm: f64, taut_at_kink: bool) -> (Vector3<f64>, Matrix3<f64>) {
        let pose = Pose::from_q(q);
        let rotation = pose.rotation();
        let mut load = Vector3::new(0.0, 0.0, external_moment_nmm(m_ext_nm));
        let mut jac = Matrix3::zeros();
        for c in &self.cables {
            c.accumulate(&pose, &rotation, taut_at_kink, &mut load, &mut jac);
        }
        for c in &self.contacts {
            c.accumulate(&pose, &rotation, &mut load, &mut jac);
        }
        (load, jac)
    }

    /// The tangent stiffness at q (see [`tangent_stiffness`]) with every cable exactly at slack
    /// counted slack: the stiffness that is certainly there whichever way the joint moves. It
    /// differs from the Jacobian's only where a cable sits exactly at its kink, as every cable
    /// does at neutral.
    pub fn stiffness_at(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        let (r, jac) = self.assemble(q, 0.0, false);
        tangent_stiffness(q, &r, &jac)
    }

    /// Elastic energy of all cables and contacts \[N·mm\]. The residual of Eq. (19) is the
    /// negative gradient of V − M_z θ (its moment taken about the TFS origin, which equals the
    /// generalised force in θ wherever the forces balance).
    pub fn energy(&self, q: &Vector3<f64>) -> f64 {
        let pose = Pose::from_q(q);
        let rotation = pose.rotation();
        self.cables.iter().map(|c| c.energy(&pose, &rotation)).sum::<f64>()
            + self.contacts.iter().map(|c| c.energy(&pose, &rotation)).sum::<f64>()
    }

    /// Residual loads only (Eq. 19).
    pub fn residual(&self, q: &Vector3<f64>, m_ext_nm: f64) -> Vector3<f64> {
        self.residual_and_jacobian(q, m_ext_nm).0
    }

    /// Magnitude of the summed contact force of all pairs at a placement \[N\]: the
    /// [`ModelState::contact_force`] of its state, without the cables'.
    pub fn contact_force(&self, at: &PlacementOf<f64>) -> f64 {
        summed_force(self.contacts.iter().map(|c| c.state(at).load))
    }

    /// Per-element state at q, for reports.
    pub fn state(&self, q: &Vector3<f64>) -> ModelState {
        let at = PlacementOf::new([q[0], q[1], q[2]]);
        ModelState {
            cables: self.cables.iter().map(|c| c.state(&at)).collect(),
            contacts: self.contacts.iter().map(|c| c.state(&at)).collect(),
        }
    }
}

/// The atlas's Hertz pairs, their centres projected on the sagittal plane.
fn contacts(atlas: &Atlas) -> Result<Vec<Contact>> {
    atlas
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
        .collect()
}

/// The tangent stiffness at q: the Hessian of the elastic energy in q = (θ, px, py), rows and
/// columns in that order, from the residual `r` and Jacobian `jac` of Eq. (19) at q. It is
/// symmetric (the forces derive from a potential and the external moment is constant); the
/// residual's moment is about the TFS origin, so its θ row is shifted to the TCS origin first:
/// Q_θ = M − p × F.
pub fn tangent_stiffness(q: &Vector3<f64>, r: &Vector3<f64>, jac: &Matrix3<f64>) -> Matrix3<f64> {
    let (px, py) = (q[1], q[2]);
    let (fx, fy) = (r[0], r[1]);
    let mut k = Matrix3::zeros();
    for j in 0..3 {
        k[(0, j)] = -jac[(2, j)] + px * jac[(1, j)] - py * jac[(0, j)];
        k[(1, j)] = -jac[(0, j)];
        k[(2, j)] = -jac[(1, j)];
    }
    k[(0, 1)] += fy;
    k[(0, 2)] -= fx;
    k
}

/// The acceptance measure of the paper: |ΣFx| + |ΣFy| + |ΣM|.
pub fn residual_l1(r: &Vector3<f64>) -> f64 {
    r.abs().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::atlas::Atlas;
    use proptest::prelude::*;

    fn bundled() -> Atlas {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019.toml");
        Atlas::from_file(&path).unwrap()
    }

    fn model(law: Law) -> PlanarModel {
        let atlas = bundled();
        let params: Vec<[f64; 2]> = atlas.ligaments.iter().map(|l| [l.a * 0.8, l.b * 0.9]).collect();
        PlanarModel::new(&atlas, law, &params).unwrap()
    }

    #[test]
    fn neutral_is_unloaded_and_the_moment_sign_follows_the_paper() {
        let m = model(Law::Funk);
        assert_eq!(m.residual(&Vector3::zeros(), 0.0), Vector3::zeros());
        // +1 N·m is plantarflexion: −1000 N·mm about z.
        assert_eq!(m.residual(&Vector3::zeros(), 1.0), Vector3::new(0.0, 0.0, -1000.0));
        assert_eq!(paper_angle_deg(-std::f64::consts::FRAC_PI_2), 90.0);
        assert_eq!(paper_angle_deg(0.0).to_string(), "0");
    }

    #[test]
    fn att_is_loaded_in_plantarflexion_and_ptt_in_dorsiflexion() {
        let m = model(Law::Funk);
        let att = m.cables.iter().position(|c| c.name == "ATT").unwrap();
        let ptt = m.cables.iter().position(|c| c.name == "PTT").unwrap();
        let plantar = m.state(&Vector3::new(-0.2, 0.0, 0.0));
        let dorsi = m.state(&Vector3::new(0.2, 0.0, 0.0));
        assert!(plantar.cables[att].force > 0.0 && plantar.cables[ptt].force == 0.0);
        assert!(dorsi.cables[ptt].force > 0.0 && dorsi.cables[att].force == 0.0);
    }

    proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(19), ..Default::default() })]

        /// The residual is minus the gradient of the energy, the tangent stiffness is its
        /// Hessian and is symmetric, at any pose, for every law.
        #[test]
        fn residual_and_stiffness_derive_from_the_energy(theta in -0.6f64..0.6, px in -2.0f64..2.0, py in -2.0f64..2.0,
                                                         law in 0usize..3) {
            let law = [Law::Funk, Law::Literal, Law::Blankevoort][law];
            let atlas = bundled();
            let params: Vec<[f64; 2]> = atlas.ligaments.iter()
                .map(|l| if law == Law::Blankevoort { [90.0, 0.04] } else { [l.a * 0.8, l.b * 0.9] }).collect();
            let m = PlanarModel::new(&atlas, law, &params).unwrap();
            let q = Vector3::new(theta, px, py);
            let s = m.state(&q);
            prop_assume!(s.cables.iter().all(|c| c.strain.abs() > 1e-4));
            prop_assume!(s.contacts.iter().all(|c| c.penetration.abs() > 1e-4));
            let (r, jac) = m.residual_and_jacobian(&q, 0.0);
            let k = tangent_stiffness(&q, &r, &jac);
            let scale = k.abs().max() + 1.0;
            prop_assert!((k - k.transpose()).abs().max() <= 1e-9 * scale, "asymmetric {k}");
            // Generalised forces (Q_θ, Fx, Fy) = −∇V, with Q_θ = M − p × F.
            let generalised = |q: &Vector3<f64>| {
                let r = m.residual(q, 0.0);
                Vector3::new(r[2] - (q[1] * r[1] - q[2] * r[0]), r[0], r[1])
            };
            let g = generalised(&q);
            for j in 0..3 {
                let h = if j == 0 { 1e-7 } else { 1e-6 };
                let mut dq = Vector3::zeros();
                dq[j] = h;
                let dv = (m.energy(&(q + dq)) - m.energy(&(q - dq))) / (2.0 * h);
                prop_assert!((dv + g[j]).abs() <= 1e-6 * (g.abs().max() + 1.0), "dV/dq{j} = {dv} vs {}", -g[j]);
                let dg = (generalised(&(q + dq)) - generalised(&(q - dq))) / (2.0 * h);
                for i in 0..3 {
                    prop_assert!((k[(i, j)] + dg[i]).abs() <= 1e-5 * scale, "K[{i},{j}] = {} vs {}", k[(i, j)], -dg[i]);
                }
            }
        }

        /// The analytic Jacobian of Eq. (19) matches central differences away from kinks.
        #[test]
        fn jacobian_matches_central_differences(theta in -0.6f64..0.6, px in -2.0f64..2.0, py in -2.0f64..2.0,
                                                literal in any::<bool>()) {
            let m = model(if literal { Law::Literal } else { Law::Funk });
            let q = Vector3::new(theta, px, py);
            let s = m.state(&q);
            prop_assume!(s.cables.iter().all(|c| c.strain.abs() > 1e-4));
            prop_assume!(s.contacts.iter().all(|c| c.penetration.abs() > 1e-4));
            let (_, jac) = m.residual_and_jacobian(&q, 0.7);
            for k in 0..3 {
                let h = if k == 0 { 1e-7 } else { 1e-6 };
                let mut dq = Vector3::zeros();
                dq[k] = h;
                let fd = (m.residual(&(q + dq), 0.7) - m.residual(&(q - dq), 0.7)) / (2.0 * h);
                for i in 0..3 {
                    let scale = jac.column(k).abs().max() + 1.0;
                    prop_assert!((jac[(i, k)] - fd[i]).abs() <= 1e-5 * scale,
                        "J[{i},{k}] = {} vs {} at {q:?}", jac[(i, k)], fd[i]);
                }
            }
        }
    }
}

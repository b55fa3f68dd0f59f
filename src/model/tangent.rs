//! An atlas's numbers over any [`Real`]: in f64 they are the atlas; as dual numbers seeded on
//! chosen parameters they start the exact sensitivities of a run (targets, fits, equilibria)
//! to those parameters.

use super::cable::CableOf;
use super::contact::{hertz_stiffness, ContactOf};
use super::law::Law;
use crate::error::{Error, Result};
use crate::geometry::atlas::{Atlas, ContactSpec, LigamentSpec};
use crate::geometry::parameter::{Field, ParameterPath};
use crate::solver::dual::{Dual, Real};

/// A ligament's numbers (see [`LigamentSpec`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LigamentOf<T> {
    /// Attachment on the TFS \[mm\].
    pub tfs: [T; 3],
    /// Attachment on the TCS \[mm\], TCS frame.
    pub tcs: [T; 3],
    /// Literature A \[N\].
    pub a: T,
    /// Literature B.
    pub b: T,
    /// Strain at neutral ε₀.
    pub reference_strain: T,
}

/// A contact pair's numbers (see [`ContactSpec`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ContactSpecOf<T> {
    /// Female sphere centre \[mm\].
    pub tfs_center: [T; 3],
    /// Female radius \[mm\].
    pub tfs_radius: T,
    /// Male sphere centre \[mm\], TCS frame.
    pub tcs_center: [T; 3],
    /// Male radius \[mm\].
    pub tcs_radius: T,
    /// Young's modulus \[MPa\].
    pub e: T,
    /// Poisson's ratio.
    pub nu: T,
}

/// An atlas's numbers, in atlas order.
#[derive(Clone, Debug)]
pub(crate) struct AtlasOf<T> {
    /// Per ligament.
    pub ligaments: Vec<LigamentOf<T>>,
    /// Per contact pair.
    pub contacts: Vec<ContactSpecOf<T>>,
}

fn norm<T: Real>(v: [T; 3]) -> T {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl<T: Real> LigamentOf<T> {
    /// Length in 3D at the neutral pose \[mm\]: the attachment distance.
    pub fn neutral_length_3d(&self) -> T {
        norm([self.tcs[0] - self.tfs[0], self.tcs[1] - self.tfs[1], self.tcs[2] - self.tfs[2]])
    }

    /// Length in 3D \[mm\] with the TCS end carried by the planar pose q = (θ, px, py): the TCS
    /// attachment turns about z and moves in the sagittal plane, its z unchanged (Eqs. 1, 4).
    pub(crate) fn length_3d_at(&self, q: [T; 3]) -> T {
        let (s, c) = (q[0].sin(), q[0].cos());
        let b = self.tcs;
        norm([c * b[0] - s * b[1] + q[1] - self.tfs[0], s * b[0] + c * b[1] + q[2] - self.tfs[1], b[2] - self.tfs[2]])
    }

    /// Slack length in 3D \[mm\] (Eq. 7): the neutral length over 1 + ε₀.
    pub fn slack_length_3d(&self) -> T {
        self.neutral_length_3d() / (self.reference_strain + 1.0)
    }

    /// Slack length of the planar cable \[mm\] (Eq. 7): the projected distance over 1 + ε₀.
    pub fn slack_length_2d(&self) -> T {
        let (dx, dy) = (self.tcs[0] - self.tfs[0], self.tcs[1] - self.tfs[1]);
        (dx * dx + dy * dy).sqrt() / (self.reference_strain + 1.0)
    }

    /// The planar cable of this ligament with planar stiffness `params` (Eqs. 3–9).
    pub fn cable(&self, law: Law, params: [T; 2]) -> CableOf<T> {
        CableOf {
            tfs: [self.tfs[0], self.tfs[1]],
            tcs: [self.tcs[0], self.tcs[1]],
            slack_length: self.slack_length_2d(),
            depth: T::c(0.0),
            law,
            params,
        }
    }
}

impl<T: Real> ContactSpecOf<T> {
    /// The planar pair: centres projected, K from E, ν and the radii (Eq. 12).
    pub fn contact(&self) -> ContactOf<T> {
        ContactOf {
            tfs_center: [self.tfs_center[0], self.tfs_center[1]],
            tcs_center: [self.tcs_center[0], self.tcs_center[1]],
            r_a: self.tfs_radius,
            r_b: self.tcs_radius,
            stiffness: hertz_stiffness(self.e, self.nu, self.tfs_radius, self.tcs_radius),
        }
    }
}

impl LigamentOf<f64> {
    /// The numbers of a ligament of an atlas.
    pub fn of(l: &LigamentSpec) -> LigamentOf<f64> {
        LigamentOf { tfs: l.tfs, tcs: l.tcs, a: l.a, b: l.b, reference_strain: l.reference_strain }
    }
}

impl<const N: usize> AtlasOf<Dual<N>> {
    /// The atlas's numbers as dual numbers whose k-th derivative is by `parameters[k]`, except
    /// those `held` (a modification that replaces a value cuts it from the parameters).
    /// Err if a parameter names nothing in the atlas or there are more than N.
    pub fn seeded(atlas: &Atlas, parameters: &[ParameterPath], held: &[ParameterPath]) -> Result<AtlasOf<Dual<N>>> {
        if parameters.len() > N {
            return Err(Error::invalid(
                "sensitivities",
                "parameters",
                "len",
                parameters.len().to_string(),
                &format!("one pass carries at most {N} parameters"),
            ));
        }
        let c = |v: f64| Dual::<N>::c(v);
        let mut numbers = AtlasOf {
            ligaments: atlas
                .ligaments
                .iter()
                .map(|l| LigamentOf {
                    tfs: l.tfs.map(c),
                    tcs: l.tcs.map(c),
                    a: c(l.a),
                    b: c(l.b),
                    reference_strain: c(l.reference_strain),
                })
                .collect(),
            contacts: atlas
                .contacts
                .iter()
                .map(|s: &ContactSpec| ContactSpecOf {
                    tfs_center: s.tfs_center.map(c),
                    tfs_radius: c(s.tfs_radius),
                    tcs_center: s.tcs_center.map(c),
                    tcs_radius: c(s.tcs_radius),
                    e: c(s.e),
                    nu: c(s.nu),
                })
                .collect(),
        };
        for (k, p) in parameters.iter().enumerate() {
            if held.contains(p) {
                continue;
            }
            let ligament = atlas.ligament_index(&p.entry).map(|i| &mut numbers.ligaments[i]);
            let contact = atlas.contacts.iter().position(|c| c.name == p.entry).map(|i| &mut numbers.contacts[i]);
            let slot = match (p.field, ligament, contact) {
                (Field::Tfs(j), Some(l), _) => &mut l.tfs[j],
                (Field::Tcs(j), Some(l), _) => &mut l.tcs[j],
                (Field::A, Some(l), _) => &mut l.a,
                (Field::B, Some(l), _) => &mut l.b,
                (Field::ReferenceStrain, Some(l), _) => &mut l.reference_strain,
                (Field::TfsCenter(j), _, Some(c)) => &mut c.tfs_center[j],
                (Field::TcsCenter(j), _, Some(c)) => &mut c.tcs_center[j],
                (Field::TfsRadius, _, Some(c)) => &mut c.tfs_radius,
                (Field::TcsRadius, _, Some(c)) => &mut c.tcs_radius,
                (Field::E, _, Some(c)) => &mut c.e,
                (Field::Nu, _, Some(c)) => &mut c.nu,
                _ => {
                    return Err(Error::invalid(
                        "sensitivities",
                        "parameter",
                        "parameter",
                        format!("{:?}", p.to_string()),
                        &format!("the atlas has no ligament or contact `{}` with this number", p.entry),
                    ))
                }
            };
            slot.d[k] = 1.0;
        }
        Ok(numbers)
    }
}

//! 3D targets (Section 2.3): each ligament of the 3D model, with its literature (A, B), under
//! displacements of the TCS; the magnitude of its force projected on the sagittal plane is what
//! its planar cable must reproduce at its planar strain.

use serde::{Deserialize, Serialize};

use crate::geometry::atlas::{Atlas, LigamentSpec};
use crate::model::law::Law;
use crate::model::tangent::LigamentOf;
use crate::solver::dual::Real;

/// The paper's four displacements of the TCS \[mm\]: ±4 mm along x and along y.
pub(crate) const PAPER_DISPLACEMENTS_MM: [[f64; 3]; 4] =
    [[4.0, 0.0, 0.0], [-4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, -4.0, 0.0]];

/// One ligament under one displacement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TargetPoint {
    /// Translation of the TCS \[mm\].
    pub displacement: [f64; 3],
    /// Strain of the 3D ligament (Eq. 7 in 3D).
    pub strain_3d: f64,
    /// Force of the 3D ligament with literature (A, B) \[N\] (Eq. 8 in 3D).
    pub force_3d: f64,
    /// Magnitude of that force projected on the sagittal plane, F_3D/sag \[N\].
    pub force_3d_sag: f64,
    /// Strain of the planar cable, ε_2D (Eq. 7 on the projected attachments).
    pub strain_2d: f64,
}

/// All target points of one ligament.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LigamentTargets {
    /// The ligament.
    pub name: String,
    /// 3D slack length \[mm\].
    pub slack_length_3d: f64,
    /// Planar slack length \[mm\] (Eq. 7).
    pub slack_length_2d: f64,
    /// One point per displacement.
    pub points: Vec<TargetPoint>,
}

impl LigamentTargets {
    /// The planar B whose law at ε_2D has the shape the 3D law (B = `b_3d`) has at ε_3D, at
    /// the most loaded displacement: a start for the fit close to its minimum.
    pub(crate) fn strain_mapped_b(&self, law: Law, b_3d: f64) -> Option<f64> {
        let p = self
            .points
            .iter()
            .filter(|p| p.strain_2d > 0.0 && p.strain_3d > 0.0)
            .max_by(|x, y| x.force_3d_sag.total_cmp(&y.force_3d_sag))?;
        Some(law.b_for_strain_ratio(b_3d, p.strain_2d / p.strain_3d)).filter(|b| b.is_finite() && *b > 0.0)
    }
}

/// The 3D targets of every ligament.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Targets {
    /// The law of the 3D model.
    pub law: Law,
    /// Per ligament, in atlas order.
    pub ligaments: Vec<LigamentTargets>,
}

/// One target point over any [`Real`] (see [`TargetPoint`]): dual numbers carry its
/// sensitivities to the atlas.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TargetPointOf<T> {
    /// Strain of the 3D ligament.
    pub strain_3d: T,
    /// Its force with literature (A, B) \[N\].
    pub force_3d: T,
    /// That force projected on the sagittal plane \[N\].
    pub force_3d_sag: T,
    /// Strain of the planar cable.
    pub strain_2d: T,
}

/// One ligament of the 3D model, with literature stiffness, under a translation `d` of the TCS
/// (Eqs. 3, 7, 8 in 3D and on the projected attachments): the one definition of a target point.
pub(crate) fn target_point_of<T: Real>(l: &LigamentOf<T>, law: Law, d: &[f64; 3]) -> TargetPointOf<T> {
    let v = [l.tcs[0] + d[0] - l.tfs[0], l.tcs[1] + d[1] - l.tfs[1], l.tcs[2] + d[2] - l.tfs[2]];
    let length_3d = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let slack_3d = l.slack_length_3d();
    let strain_3d = (length_3d - slack_3d) / slack_3d;
    let force_3d = law.force([l.a, l.b], strain_3d);
    let (ux, uy) = (v[0] / length_3d, v[1] / length_3d);
    let force_3d_sag = force_3d * (ux * ux + uy * uy).sqrt();
    let length_2d = (v[0] * v[0] + v[1] * v[1]).sqrt();
    let slack_2d = l.slack_length_2d();
    TargetPointOf { strain_3d, force_3d, force_3d_sag, strain_2d: (length_2d - slack_2d) / slack_2d }
}

/// One ligament of the 3D model, with literature stiffness, under a translation `d` of the TCS.
pub fn target_point(spec: &LigamentSpec, law: Law, d: &[f64; 3]) -> TargetPoint {
    let p = target_point_of(&LigamentOf::of(spec), law, d);
    TargetPoint {
        displacement: *d,
        strain_3d: p.strain_3d,
        force_3d: p.force_3d,
        force_3d_sag: p.force_3d_sag,
        strain_2d: p.strain_2d,
    }
}

impl Targets {
    /// Targets of every ligament of `atlas` under every displacement.
    pub fn compute(atlas: &Atlas, law: Law, displacements: &[[f64; 3]]) -> Targets {
        let ligaments = atlas
            .ligaments
            .iter()
            .map(|spec| LigamentTargets {
                name: spec.name.clone(),
                slack_length_3d: spec.slack_length_3d(),
                slack_length_2d: spec.slack_length_2d(),
                points: displacements.iter().map(|d| target_point(spec, law, d)).collect(),
            })
            .collect();
        Targets { law, ligaments }
    }

    /// Mean over ligaments of each one's peak 3D force over the displacements \[N\] (the paper's
    /// 374.92 N for its ±4 mm set).
    pub fn mean_peak_force_3d(&self) -> f64 {
        let peaks: f64 = self.ligaments.iter().map(|l| l.points.iter().map(|p| p.force_3d).fold(0.0, f64::max)).sum();
        peaks / self.ligaments.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under a translation of the TCS, the 3D cable pulls with the 3D ligament's force projected
    /// on the plane: what the calibration's targets compute by their own route.
    #[test]
    fn a_spatial_cable_pulls_with_the_targets_sagittal_force() {
        let atlas =
            Atlas::from_file(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019.toml"))
                .unwrap();
        let mut checked = 0;
        for spec in &atlas.ligaments {
            let cable =
                crate::model::cable::Cable::spatial(&spec.name, &spec.tfs, &spec.tcs, Law::Funk, [spec.a, spec.b])
                    .unwrap();
            for d in [[4.0, 0.0], [-4.0, 0.0], [0.0, 4.0], [0.0, -4.0], [2.5, -1.5], [-3.0, 3.5]] {
                let pose = crate::geometry::pose::Pose::from_q(&nalgebra::Vector3::new(0.0, d[0], d[1]));
                let state = cable.state(&crate::model::span::PlacementOf::of(&pose));
                let target = target_point(spec, Law::Funk, &[d[0], d[1], 0.0]);
                let scale = target.force_3d_sag.abs().max(1.0);
                assert!(
                    (state.force - target.force_3d_sag).abs() <= 1e-12 * scale,
                    "{} at {d:?}: {} vs {}",
                    spec.name,
                    state.force,
                    target.force_3d_sag
                );
                assert!((state.strain - target.strain_3d).abs() <= 1e-14, "{} strain", spec.name);
                checked += usize::from(target.force_3d_sag > 0.0);
            }
        }
        assert!(checked >= 10, "only {checked} taut cases");
    }

    fn spec(tfs: [f64; 3], tcs: [f64; 3]) -> LigamentSpec {
        LigamentSpec { name: "L".into(), tfs, tcs, a: 2.0, b: 10.0, reference_strain: 0.0, source: String::new() }
    }

    #[test]
    fn a_ligament_in_a_sagittal_plane_has_equal_2d_and_3d_targets() {
        let s = spec([0.0, 10.0, 5.0], [0.0, 0.0, 5.0]);
        let p = target_point(&s, Law::Funk, &[0.0, -2.0, 0.0]);
        assert!((p.strain_3d - 0.2).abs() < 1e-15 && (p.strain_2d - 0.2).abs() < 1e-15);
        assert!((p.force_3d - 2.0 * (2.0f64.exp() - 1.0)).abs() < 1e-13);
        assert_eq!(p.force_3d, p.force_3d_sag);
    }

    #[test]
    fn projection_scales_by_the_sagittal_cosine() {
        // 3-4-5 triangle: the ligament runs (0, −3, 4) so its sagittal cosine is 3/5 at neutral.
        let s = spec([0.0, 3.0, 0.0], [0.0, 0.0, 4.0]);
        let p = target_point(&s, Law::Funk, &[0.0, -1.0, 0.0]);
        let l = (16.0f64 + 16.0).sqrt();
        assert!((p.strain_3d - (l - 5.0) / 5.0).abs() < 1e-15);
        assert!((p.force_3d_sag - p.force_3d * 4.0 / l).abs() < 1e-13);
        assert!((p.strain_2d - 1.0 / 3.0).abs() < 1e-15);
    }
}

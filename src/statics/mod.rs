//! Planar statics: the assembled model and its energy, equilibrium solves (Eq. 19), the
//! reduced problem at a prescribed angle, the reduced-moment scan, stability, and sweeps.
//!
//! Imports within the layer run one way: `model`, `outcome` and `stability` are leaves;
//! `angle` uses them; `bracket` uses `angle`; `equilibrium` (Newton, then the scan) uses
//! `bracket`; `sweep` uses them all.

pub mod angle;
pub mod bracket;
pub mod equilibrium;
pub mod model;
pub mod outcome;
pub mod sensitivity;
pub mod stability;
pub mod sweep;

/// Hand-made models with known behaviour, for the unit tests of this layer.
#[cfg(test)]
pub(crate) mod fixtures {
    use nalgebra::Vector2;

    use super::model::PlanarModel;
    use crate::model::cable::Cable;
    use crate::model::contact::Contact;
    use crate::model::law::Law;

    /// A ball in a socket, both centred at the origin (r_a − r_b = 0.1 mm of play), and one
    /// Funk cable from (0, 30) on the TFS to (10, 30) on the TCS: exactly slack at neutral, it
    /// stretches as θ falls, slackens as θ grows and is taut again beyond θ = 2 atan(1/3) ≈
    /// 0.64 rad.
    pub(crate) fn ball_and_cable() -> PlanarModel {
        PlanarModel {
            cables: vec![
                Cable::new("C", Vector2::new(0.0, 30.0), Vector2::new(10.0, 30.0), Law::Funk, [5.0, 20.0]).unwrap()
            ],
            contacts: vec![Contact::new("ball", Vector2::zeros(), Vector2::zeros(), 20.0, 19.9, 10.0, 0.46).unwrap()],
        }
    }
}

//! The trade-off between an identification's targets and the anatomy, as points (one atlas
//! each, scored for fidelity and plausibility by `jobs::tradeoff`): its Pareto front and the
//! choice of the criterion in docs/identify.md. Fidelity is to the paper's reported values where the
//! experiment reproduces the paper's simulations, else to the identification's own targets (a
//! 6-DOF laxity fit, say).

use serde::{Deserialize, Serialize};

/// One atlas of the trade-off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TradeoffPoint {
    /// `weight W`, or the reference atlas's name.
    pub label: String,
    /// The anatomical priors' weight (None for a reference atlas).
    pub weight: Option<f64>,
    /// Whether the identification converged (a reference atlas: true).
    pub converged: bool,
    /// The paper's headline numbers within 5 % (None: the experiment has none of the paper's
    /// simulations).
    pub headline_within_5pct: Option<usize>,
    /// RMS relative difference over the paper's reported values (None as above).
    pub rms_relative: Option<f64>,
    /// RMS relative difference over the identification's targets (identify.json's
    /// `rms_relative_identified` for an identified atlas).
    pub targets_rms_relative: f64,
    /// Worst |z| over the lengths and length changes.
    pub worst_abs_z: f64,
    /// Whether every length change has its in-vivo sign (None: the experiment has no sagittal
    /// sweep to assess them on).
    pub signs_as_in_vivo: Option<bool>,
    /// Whether no other point is at least as good on both axes (fidelity, worst |z|) and better
    /// on one.
    pub pareto: bool,
}

impl TradeoffPoint {
    /// The fidelity axis: the RMS over the paper's values where there are any, else over the
    /// identification's targets.
    pub fn fidelity(&self) -> f64 {
        self.rms_relative.unwrap_or(self.targets_rms_relative)
    }
}

/// Marks the points no other point dominates (lower or equal fidelity RMS and worst |z|, one
/// strictly).
pub(crate) fn mark_pareto(points: &mut [TradeoffPoint]) {
    let axes: Vec<(f64, f64)> = points.iter().map(|p| (p.fidelity(), p.worst_abs_z)).collect();
    for (i, p) in points.iter_mut().enumerate() {
        let (r, z) = axes[i];
        p.pareto = !axes.iter().any(|&(r2, z2)| r2 <= r && z2 <= z && (r2 < r || z2 < z));
    }
}

/// The chosen atlas: of the converged points with every |z| ≤ `max_z` and no sign against the
/// in-vivo one, the one with the most headline numbers within 5 %, then the best fidelity. None
/// if none qualifies.
pub fn choose(points: &[TradeoffPoint], max_z: f64) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            p.weight.is_some() && p.converged && p.signs_as_in_vivo != Some(false) && p.worst_abs_z <= max_z
        })
        .max_by(|(_, a), (_, b)| {
            a.headline_within_5pct.cmp(&b.headline_within_5pct).then(b.fidelity().total_cmp(&a.fidelity()))
        })
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(rms: f64, z: f64, within: usize, signs: bool) -> TradeoffPoint {
        TradeoffPoint {
            label: String::new(),
            weight: Some(0.0),
            converged: true,
            headline_within_5pct: Some(within),
            rms_relative: Some(rms),
            targets_rms_relative: 1.0,
            worst_abs_z: z,
            signs_as_in_vivo: Some(signs),
            pareto: false,
        }
    }

    #[test]
    fn the_front_keeps_the_undominated_and_the_choice_follows_the_criterion() {
        let mut p = vec![
            point(0.08, 2.4, 10, false),
            point(0.09, 1.0, 10, true),
            point(0.10, 1.2, 9, true),
            point(0.12, 0.5, 8, true),
        ];
        mark_pareto(&mut p);
        assert_eq!(p.iter().map(|p| p.pareto).collect::<Vec<_>>(), [true, true, false, true]);
        // The first is most faithful but fails the signs and |z| <= 2; the second wins on count.
        assert_eq!(choose(&p, 2.0), Some(1));
        assert_eq!(choose(&p, 0.4), None);
        // Without the paper's simulations, the targets' RMS is the fidelity, and signs that
        // cannot be assessed do not disqualify.
        let spatial = |rms: f64, z: f64| TradeoffPoint {
            headline_within_5pct: None,
            rms_relative: None,
            targets_rms_relative: rms,
            signs_as_in_vivo: None,
            ..point(0.0, z, 0, true)
        };
        let mut p = vec![spatial(0.3, 0.5), spatial(0.1, 1.5), spatial(0.2, 1.6), spatial(0.05, 2.5)];
        mark_pareto(&mut p);
        assert_eq!(p.iter().map(|p| p.pareto).collect::<Vec<_>>(), [true, true, false, true]);
        assert_eq!(choose(&p, 2.0), Some(1));
    }
}

//! The trade-off between an identification's targets and the anatomy, as points (one atlas
//! each, scored for paper fidelity and plausibility by `jobs::tradeoff`): its Pareto front and
//! the choice of the README's criterion.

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
    /// The paper's headline numbers within 5 %.
    pub headline_within_5pct: usize,
    /// RMS relative difference over the paper's reported values.
    pub rms_relative: f64,
    /// Worst |z| over the lengths and length changes.
    pub worst_abs_z: f64,
    /// Whether every length change has its in-vivo sign.
    pub signs_as_in_vivo: bool,
    /// Whether no other point is at least as good on both axes (RMS, worst |z|) and better on one.
    pub pareto: bool,
}

/// Marks the points no other point dominates (lower or equal RMS and worst |z|, one strictly).
pub fn mark_pareto(points: &mut [TradeoffPoint]) {
    let axes: Vec<(f64, f64)> = points.iter().map(|p| (p.rms_relative, p.worst_abs_z)).collect();
    for (i, p) in points.iter_mut().enumerate() {
        let (r, z) = axes[i];
        p.pareto = !axes.iter().any(|&(r2, z2)| r2 <= r && z2 <= z && (r2 < r || z2 < z));
    }
}

/// The chosen atlas: of the converged points with every |z| ≤ `max_z` and every sign as in vivo,
/// the one with the most headline numbers within 5 %, then the lowest RMS. None if none qualifies.
pub fn choose(points: &[TradeoffPoint], max_z: f64) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.weight.is_some() && p.converged && p.signs_as_in_vivo && p.worst_abs_z <= max_z)
        .max_by(|(_, a), (_, b)| {
            a.headline_within_5pct.cmp(&b.headline_within_5pct).then(b.rms_relative.total_cmp(&a.rms_relative))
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
            headline_within_5pct: within,
            rms_relative: rms,
            worst_abs_z: z,
            signs_as_in_vivo: signs,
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
    }
}

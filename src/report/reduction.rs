//! The planar reduction's error, read from a results folder: each simulation's CSV against the
//! same simulation run on the 3D-cable parent model (`{simulation}_parent.csv`), load by load.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
use crate::experiment::summary::Summary;
use crate::formats::tables::SweepTable;
use crate::statics::sweep::Control;

/// The largest absolute difference of one quantity over the compared steps, and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Worst {
    /// max |planar − parent|.
    pub difference: f64,
    /// The prescribed load [N·m] (or angle \[deg\]) where it occurs.
    pub at: f64,
    /// The parent's largest magnitude of the quantity over the compared steps, for scale.
    pub parent_peak: f64,
}

/// One simulation, planar model against parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduction {
    /// The simulation.
    pub simulation: String,
    /// What was prescribed.
    pub control: Control,
    /// Steps accepted in both.
    pub compared: usize,
    /// Steps accepted in one only.
    pub unmatched: usize,
    /// The response (θ \[deg\] under moments, M [N·m] under angles) at the first and the last
    /// compared step: (planar, parent) each.
    pub ends: [(f64, f64); 2],
    /// The response.
    pub response: Worst,
    /// Per ligament (name, sagittal force \[N\]).
    pub ligaments: Vec<(String, Worst)>,
    /// The magnitude of the contact force \[N\].
    pub contact: Option<Worst>,
}

impl Reduction {
    /// Compares two sweep tables of one simulation, step by step on the prescribed value.
    /// None when no step is accepted in both.
    pub fn between(simulation: &str, control: Control, planar: &SweepTable, parent: &SweepTable) -> Option<Reduction> {
        let (key, response) = match control {
            Control::Moment => ("m_ext_nm", "theta_deg"),
            // A force sweep's tables hold the same forces row by row: its steps pair by order.
            Control::Force => ("", "theta_deg"),
            Control::Angle => ("theta_deg", "m_ext_nm"),
        };
        let keys = |t: &SweepTable| match key {
            "" => (0..t.rows.len()).map(|i| i as f64).collect(),
            key => t.column(key).unwrap_or_default(),
        };
        let (a_keys, b_keys) = (keys(planar), keys(parent));
        let pairs: Vec<(usize, usize)> =
            a_keys.iter().enumerate().filter_map(|(i, k)| b_keys.iter().position(|x| x == k).map(|j| (i, j))).collect();
        let first = *pairs.first()?;
        let last = *pairs.last()?;
        let worst = |column: &str| -> Option<Worst> {
            let (a, b) = (planar.column(column)?, parent.column(column)?);
            let mut w = Worst { difference: -1.0, at: f64::NAN, parent_peak: 0.0 };
            for &(i, j) in &pairs {
                let d = (a[i] - b[j]).abs();
                if d > w.difference {
                    w.difference = d;
                    w.at = a_keys[i];
                }
                w.parent_peak = w.parent_peak.max(b[j].abs());
            }
            Some(w)
        };
        let names: Vec<String> = planar
            .columns
            .iter()
            .filter_map(|c| c.strip_prefix("force_").and_then(|n| n.strip_suffix("_n")))
            .map(String::from)
            .collect();
        let r = |t: &SweepTable, i: usize| t.column(response).map_or(f64::NAN, |c| c[i]);
        Some(Reduction {
            simulation: simulation.to_string(),
            control,
            compared: pairs.len(),
            unmatched: a_keys.len() + b_keys.len() - 2 * pairs.len(),
            ends: [(r(planar, first.0), r(parent, first.1)), (r(planar, last.0), r(parent, last.1))],
            response: worst(response)?,
            ligaments: names.iter().filter_map(|n| Some((n.clone(), worst(&format!("force_{n}_n"))?))).collect(),
            contact: worst("contact_force_n"),
        })
    }
}

/// Every simulation of a results folder that has its parent CSV, compared.
pub fn reductions(dir: &Path, summary: &Summary) -> Result<Vec<Reduction>> {
    let mut out = Vec::new();
    for s in &summary.simulations {
        let parent = dir.join(format!("{}_parent.csv", s.name));
        if !parent.is_file() {
            continue;
        }
        let planar = SweepTable::from_csv(&dir.join(format!("{}.csv", s.name)), s.steps)?;
        let parent = SweepTable::from_csv(&parent, s.steps)?;
        out.extend(Reduction::between(&s.name, s.control, &planar, &parent));
    }
    Ok(out)
}

/// report.md's section on the planar reduction, from [`reductions`].
pub fn section(md: &mut String, reductions: &[Reduction], simulations: usize) {
    let _ = writeln!(md, "## The planar reduction against its 3D-cable parent\n");
    let _ = writeln!(
        md,
        "The calibration replaces each 3D ligament by a planar cable fitted to its sagittal force under the \
         displacements of the targets only. The parent model keeps the same planar motion (θ, px, py) and contact \
         pairs, but pulls with each 3D ligament (its literature A, B and 3D slack length), projected on the \
         sagittal plane: the model the planar cables stand in for. Both run the same simulations \
         (`SIM_parent.csv` holds the parent's); the differences below are the planar reduction's error.\n"
    );
    if reductions.is_empty() {
        let _ = writeln!(
            md,
            "This folder holds no parent sweeps (it was written before talus ran them, or the parent model could not \
             be built: `talus run` says why).\n"
        );
        return;
    }
    let _ = writeln!(
        md,
        "| simulation | steps compared | response at the first step, planar / parent | at the last step | largest difference | at |\n|---|---:|---:|---:|---:|---:|"
    );
    for r in reductions {
        let (unit, at_unit) = match r.control {
            Control::Moment => ("deg", "N·m"),
            Control::Force => ("deg", "(step)"),
            Control::Angle => ("N·m", "deg"),
        };
        let skipped = if r.unmatched > 0 { format!(" ({} accepted in one only)", r.unmatched) } else { String::new() };
        let _ = writeln!(
            md,
            "| {} | {}{} | {:.2} / {:.2} {unit} | {:.2} / {:.2} {unit} | {:.3} {unit} | {} {at_unit} |",
            r.simulation,
            r.compared,
            skipped,
            r.ends[0].0,
            r.ends[0].1,
            r.ends[1].0,
            r.ends[1].1,
            r.response.difference,
            r.response.at
        );
    }
    if reductions.len() < simulations {
        let _ = writeln!(md, "\n{} simulation(s) have no parent sweep here.", simulations - reductions.len());
    }
    let _ = writeln!(
        md,
        "\nLargest absolute difference of each ligament's sagittal force [N] between the planar model and its parent, over the compared steps \
         (the parent's peak in brackets):\n"
    );
    let mut header = "| ligament |".to_string();
    let mut rule = "|---|".to_string();
    for r in reductions {
        let _ = write!(header, " {} |", r.simulation);
        rule.push_str("---:|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    let mut rows: Vec<(String, Vec<Option<Worst>>)> =
        reductions[0].ligaments.iter().map(|(n, _)| (n.clone(), Vec::new())).collect();
    rows.push(("contact".into(), Vec::new()));
    for (name, cells) in &mut rows {
        for r in reductions {
            let w = if name == "contact" {
                r.contact
            } else {
                r.ligaments.iter().find(|(n, _)| n == name).map(|(_, w)| *w)
            };
            cells.push(w);
        }
    }
    for (name, cells) in rows {
        let cells: Vec<String> = cells
            .iter()
            .map(|w| w.map_or("—".into(), |w| format!("{:.2} [{:.1}]", w.difference, w.parent_peak)))
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    let _ = writeln!(md);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[[f64; 4]]) -> SweepTable {
        SweepTable {
            columns: ["m_ext_nm", "theta_deg", "force_ATT_n", "contact_force_n"].map(String::from).to_vec(),
            rows: rows.iter().map(|r| r.to_vec()).collect(),
        }
    }

    #[test]
    fn steps_are_matched_on_the_load_and_the_worst_difference_found() {
        let planar = table(&[[-1.0, -10.0, 5.0, 7.0], [0.0, 0.0, 0.0, 0.0], [1.0, 12.0, 0.0, 9.0]]);
        // The parent misses the load 0 and differs most in θ at +1, in force at −1.
        let parent = table(&[[-1.0, -10.5, 7.5, 7.0], [1.0, 13.0, 0.0, 8.0], [2.0, 20.0, 1.0, 1.0]]);
        let r = Reduction::between("s", Control::Moment, &planar, &parent).unwrap();
        assert_eq!((r.compared, r.unmatched), (2, 2));
        assert_eq!(r.ends, [(-10.0, -10.5), (12.0, 13.0)]);
        assert_eq!(r.response, Worst { difference: 1.0, at: 1.0, parent_peak: 13.0 });
        assert_eq!(r.ligaments, vec![("ATT".to_string(), Worst { difference: 2.5, at: -1.0, parent_peak: 7.5 })]);
        assert_eq!(r.contact, Some(Worst { difference: 1.0, at: 1.0, parent_peak: 8.0 }));
        let disjoint = table(&[[5.0, 1.0, 1.0, 1.0]]);
        assert_eq!(Reduction::between("s", Control::Moment, &planar, &disjoint), None);
        let mut md = String::new();
        section(&mut md, &[r], 2);
        assert!(
            md.contains(
                "| s | 2 (2 accepted in one only) | -10.00 / -10.50 deg | 12.00 / 13.00 deg | 1.000 deg | 1 N·m |"
            ),
            "{md}"
        );
        assert!(md.contains("| ATT | 2.50 [7.5] |") && md.contains("| contact | 1.00 [8.0] |"), "{md}");
        assert!(md.contains("1 simulation(s) have no parent sweep here."), "{md}");
    }

    #[test]
    fn a_folder_without_parent_sweeps_says_so() {
        let mut md = String::new();
        section(&mut md, &[], 3);
        assert!(md.contains("This folder holds no parent sweeps"), "{md}");
    }
}

//! Anatomy an atlas must respect whatever its numbers: each named ligament on its own side of
//! the joint, and the side the file declares. In the TFS frame z = x × y points laterally on a
//! right ankle and medially on a left one; the deltoid ligaments (ATT, TC, PTT) are medial, the
//! lateral collateral ones (ATF, CF, PTF) lateral.

use std::path::Path;

use crate::error::{Error, Result};

/// The medial (deltoid) ligaments of the model.
pub(crate) const MEDIAL: [&str; 3] = ["ATT", "TC", "PTT"];

/// The lateral collateral ligaments of the model.
pub(crate) const LATERAL: [&str; 3] = ["ATF", "CF", "PTF"];

/// How far past the sagittal plane (z = 0) an attachment may lie on the other side of the joint
/// and still be accepted \[mm\], with a plausibility note ([`near_midline`]): twice the 1 mm SD of
/// a perturbation study's attachments, so that a sample of an attachment 2 mm from the plane is
/// analysed, not refused. Beyond it the ligament is on the wrong side and the atlas refused.
pub const SIDE_MARGIN_MM: f64 = 2.0;

/// An attachment on the other side of the sagittal plane than its ligament's, within
/// [`SIDE_MARGIN_MM`]: accepted, and named in the run's plausibility.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct MidlineNote {
    /// The ligament.
    pub ligament: String,
    /// `tfs` or `tcs`.
    pub attachment: String,
    /// Its z \[mm\] (TFS frame).
    pub z_mm: f64,
    /// `medial` or `lateral`: the side the ligament belongs on.
    pub belongs: String,
}

/// A ligament's name and its two attachments \[mm\], as the atlas holds them.
pub struct Attachments<'a> {
    /// The ligament's name.
    pub name: &'a str,
    /// On the TFS.
    pub tfs: [f64; 3],
    /// On the TCS.
    pub tcs: [f64; 3],
}

/// +1 if a ligament of this name belongs on the lateral side, −1 on the medial side, None for a
/// name the model does not know (it is not checked).
fn lateral_sign(name: &str) -> Option<f64> {
    if LATERAL.contains(&name) {
        Some(1.0)
    } else if MEDIAL.contains(&name) {
        Some(-1.0)
    } else {
        None
    }
}

/// The atlas's declared side is `left`, `right` or omitted (right), and no named ligament's
/// attachment lies on the other side of the joint: z ≥ 0 for a lateral ligament of a right
/// atlas, z ≤ 0 for a medial one, the reverse for a left atlas, each within [`SIDE_MARGIN_MM`]
/// (z = 0, on the sagittal plane, is either side: a planar model's export). An atlas whose
/// every named ligament is on the mirrored side is refused as the other side's.
pub(crate) fn check_sides(side: &str, ligaments: &[Attachments], path: &Path) -> Result<()> {
    let side = side.trim();
    let left = side.eq_ignore_ascii_case("left");
    if !(side.is_empty() || left || side.eq_ignore_ascii_case("right")) {
        return Err(Error::invalid(path, "[meta]", "side", format!("{side:?}"), "must be \"left\" or \"right\""));
    }
    // +1 where z = x × y points laterally (right), −1 where it points medially (left).
    let lateral_z = if left { -1.0 } else { 1.0 };
    let named: Vec<(usize, &Attachments, f64)> =
        ligaments.iter().enumerate().filter_map(|(i, l)| lateral_sign(l.name).map(|s| (i, l, s * lateral_z))).collect();
    let wrong = |l: &Attachments, expected: f64| {
        [("tfs", l.tfs), ("tcs", l.tcs)].into_iter().find(|(_, p)| p[2] * expected < -SIDE_MARGIN_MM || p[2].is_nan())
    };
    let Some((i, l, expected, (field, point))) = named.iter().find_map(|&(i, l, e)| wrong(l, e).map(|w| (i, l, e, w)))
    else {
        return Ok(());
    };
    let declared = if left { "left" } else { "right" };
    let mirrored = named.iter().all(|&(_, l, e)| [l.tfs, l.tcs].iter().all(|p| p[2] * e < 0.0));
    if mirrored && named.len() > 1 {
        let other = if left { "right" } else { "left" };
        return Err(Error::invalid(
            path,
            "[meta]",
            "side",
            format!("{declared:?}"),
            &format!(
                "every lateral ligament ({}) lies at z {} 0 and every medial one ({}) at z {} 0: these are a {other} \
                 ankle's coordinates (in a {declared} atlas z = x × y points {}); set side = \"{other}\" or mirror z",
                LATERAL.join(", "),
                if lateral_z > 0.0 { "<" } else { ">" },
                MEDIAL.join(", "),
                if lateral_z > 0.0 { ">" } else { "<" },
                if left { "medially" } else { "laterally" },
            ),
        ));
    }
    let (kind, on) = if expected * lateral_z > 0.0 { ("lateral", "medial") } else { ("medial", "lateral") };
    Err(Error::invalid(
        path,
        &format!("ligament[{i}]"),
        field,
        format!("{point:?}"),
        &format!(
            "{} is a {kind} ligament, but this attachment lies on the {on} side (z = {}; in a {declared} atlas \
             z = x × y points {}, so a {kind} attachment has z {} 0, or at most {SIDE_MARGIN_MM} mm past it)",
            l.name,
            point[2],
            if left { "medially" } else { "laterally" },
            if expected > 0.0 { ">" } else { "<" },
        ),
    ))
}

/// The attachments that lie past the sagittal plane on the other side than their ligament's,
/// within [`SIDE_MARGIN_MM`] (an atlas `check_sides` accepted): the plausibility's notes.
pub fn near_midline(side: &str, ligaments: &[Attachments]) -> Vec<MidlineNote> {
    let lateral_z = if side.trim().eq_ignore_ascii_case("left") { -1.0 } else { 1.0 };
    let mut notes = Vec::new();
    for l in ligaments {
        let Some(sign) = lateral_sign(l.name) else { continue };
        for (attachment, p) in [("tfs", l.tfs), ("tcs", l.tcs)] {
            if p[2] * sign * lateral_z < 0.0 {
                notes.push(MidlineNote {
                    ligament: l.name.to_string(),
                    attachment: attachment.to_string(),
                    z_mm: p[2],
                    belongs: if sign > 0.0 { "lateral" } else { "medial" }.to_string(),
                });
            }
        }
    }
    notes
}

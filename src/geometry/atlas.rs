//! The atlas file: 3D attachment points, literature stiffness and contact spheres (TOML).
//!
//! Keys are fixed because other tools read them: `[meta]`, `[[ligament]]` with `name`, `tfs`, `tcs`,
//! `A`, `B`, `source`, and `[[contact]]` with `name`, `tfs_center`, `tfs_radius`, `tcs_center`,
//! `tcs_radius`, `E`, `nu`, `source`. Coordinates are in mm in the TFS frame (x anterior,
//! y superior, z = x × y); TCS points are in the TCS frame, which equals the TFS frame at neutral.

use std::path::Path;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{parse_toml, Error, Result};

/// Shortest admissible slack length \[mm\], in 3D and in the sagittal plane; below it strain is
/// numerically meaningless.
pub(crate) const MIN_SLACK_LENGTH_MM: f64 = 1e-3;

/// Largest coordinate (and radius) an atlas may hold \[mm\]: a joint measures tens of mm.
pub(crate) const MAX_COORDINATE_MM: f64 = 1e4;

/// Largest penetration at neutral \[mm\] still taken as "touching" (rounding of the inputs).
pub(crate) const NEUTRAL_PENETRATION_TOL_MM: f64 = 1e-9;

/// Descriptive metadata of an atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// The atlas's name.
    pub name: String,
    /// `left` or `right`.
    #[serde(default)]
    pub side: String,
    /// The frame the coordinates are given in.
    #[serde(default)]
    pub frame: String,
    /// Units of the file (mm, N, MPa).
    #[serde(default)]
    pub units: String,
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// The identification `talus promote` copied this atlas from; absent from an atlas written
    /// any other way. An existing file is replaced by promote only if it carries one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub promoted: Option<Promoted>,
}

/// Where a promoted atlas comes from: the identification's folder and the hashes that pin it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Promoted {
    /// The identification's folder, as promote was given it.
    pub from: String,
    /// SHA-256 of its identify.json.
    pub identify_sha256: String,
    /// SHA-256 of the atlas file it wrote into that folder.
    pub atlas_sha256: String,
}

/// One ligament: attachments on both segments and its literature (3D) stiffness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LigamentSpec {
    /// Name (`ATT`…), used in outputs and parameter paths.
    pub name: String,
    /// Attachment on the tibia–fibula segment \[mm\], TFS frame.
    #[serde(deserialize_with = "point")]
    pub tfs: [f64; 3],
    /// Attachment on the talus–calcaneus segment \[mm\], TCS frame.
    #[serde(deserialize_with = "point")]
    pub tcs: [f64; 3],
    /// Literature stiffness coefficient A \[N\].
    #[serde(rename = "A")]
    pub a: f64,
    /// Literature stiffness exponent B [–].
    #[serde(rename = "B")]
    pub b: f64,
    /// Strain at the neutral pose (a fraction), as OpenSim's Blankevoort1991Ligament and the
    /// knee literature set slack lengths: slack length = neutral length / (1 + ε₀), in 3D and
    /// in the plane. 0, the paper's "slack at neutral", by default; > 0 is pre-tension, < 0
    /// laxity. Within ±[`MAX_REFERENCE_STRAIN`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub reference_strain: f64,
    /// Where its numbers come from.
    #[serde(default)]
    pub source: String,
}

/// Largest |reference strain| an atlas may give a ligament: 50 %, past any ligament's failure.
pub const MAX_REFERENCE_STRAIN: f64 = 0.5;

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// A point as written, `[x, y, z]`: exactly three numbers (a TOML array of another length is
/// an error, not truncated).
pub fn point<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f64; 3], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 3]>::try_from(v)
        .map_err(|v| serde::de::Error::custom(format!("expected 3 coordinates [x, y, z] in mm, found {}", v.len())))
}

/// A list of points, each `[x, y, z]` (see [`point`]).
pub fn points<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<[f64; 3]>, D::Error> {
    let v = Vec::<Vec<f64>>::deserialize(d)?;
    v.into_iter()
        .enumerate()
        .map(|(i, p)| {
            <[f64; 3]>::try_from(p).map_err(|p| {
                serde::de::Error::custom(format!(
                    "point {i}: expected 3 coordinates [x, y, z] in mm, found {}",
                    p.len()
                ))
            })
        })
        .collect()
}

/// One Hertzian sphere–sphere pair: female sphere on the TFS, male sphere on the TCS.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Name (`medial`…), used in outputs and parameter paths.
    pub name: String,
    /// Centre of the female sphere \[mm\], TFS frame.
    #[serde(deserialize_with = "point")]
    pub tfs_center: [f64; 3],
    /// Radius r_a of the female sphere \[mm\].
    pub tfs_radius: f64,
    /// Centre of the male sphere \[mm\], TCS frame.
    #[serde(deserialize_with = "point")]
    pub tcs_center: [f64; 3],
    /// Radius r_b of the male sphere \[mm\], r_b < r_a.
    pub tcs_radius: f64,
    /// Young's modulus of both spheres \[MPa\].
    #[serde(rename = "E")]
    pub e: f64,
    /// Poisson's ratio of both spheres [–].
    pub nu: f64,
    /// Where its numbers come from.
    #[serde(default)]
    pub source: String,
}

/// A whole atlas: any set of ligaments and contact pairs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Atlas {
    /// The `[meta]` table.
    pub meta: Meta,
    /// The `[[ligament]]` entries.
    #[serde(rename = "ligament")]
    pub ligaments: Vec<LigamentSpec>,
    /// The `[[contact]]` entries.
    #[serde(rename = "contact", default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactSpec>,
}

/// Projection of a 3D point on the sagittal (x, y) plane.
pub fn sagittal(v: &[f64; 3]) -> Vector2<f64> {
    Vector2::new(v[0], v[1])
}

/// A 3D point as a vector.
pub(crate) fn point3(v: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

impl LigamentSpec {
    /// Length in 3D at the neutral pose \[mm\]: the attachment distance.
    pub fn neutral_length_3d(&self) -> f64 {
        (point3(&self.tcs) - point3(&self.tfs)).norm()
    }

    /// Slack length in 3D \[mm\] (Eq. 7): the neutral length over 1 + ε₀.
    pub fn slack_length_3d(&self) -> f64 {
        self.neutral_length_3d() / (1.0 + self.reference_strain)
    }

    /// Slack length of the planar cable \[mm\] (Eq. 7): the projected attachment distance at
    /// neutral over 1 + ε₀, so that its strain at neutral is the reference strain too.
    pub fn slack_length_2d(&self) -> f64 {
        (sagittal(&self.tcs) - sagittal(&self.tfs)).norm() / (1.0 + self.reference_strain)
    }
}

impl ContactSpec {
    /// Planar penetration δ at neutral \[mm\] (Eq. 13 with the centres projected).
    pub fn neutral_penetration(&self) -> f64 {
        (sagittal(&self.tcs_center) - sagittal(&self.tfs_center)).norm() + self.tcs_radius - self.tfs_radius
    }
}

impl Atlas {
    /// A left ankle (`side = "left"`): its z axis, x × y, points medially.
    pub(crate) fn is_left(&self) -> bool {
        self.meta.side.eq_ignore_ascii_case("left")
    }

    /// Reads and validates an atlas file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Atlas> {
        let path = path.as_ref();
        let text = crate::io::read_text(path, "atlas TOML")?;
        Atlas::from_toml_str(&text, path)
    }

    /// Parses and validates atlas TOML; `path` is only used to name errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Atlas> {
        let atlas: Atlas = parse_toml(text, path, "atlas TOML")?;
        atlas.validate(path)?;
        Ok(atlas)
    }

    /// Serialises the atlas as TOML with the documented keys.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("an atlas always serialises to TOML")
    }

    /// Index of the ligament with this name.
    pub fn ligament_index(&self, name: &str) -> Option<usize> {
        self.ligaments.iter().position(|l| l.name == name)
    }

    /// Checks every rule of the file format; errors name file, entry, field and value.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let rules = Rules { path };
        if self.meta.name.trim().is_empty() {
            return Err(rules.bad(Entry::Table("[meta]"), "name", "\"\"".into(), "the atlas needs a name"));
        }
        if self.ligaments.is_empty() {
            return Err(rules.bad(
                Entry::Table("atlas"),
                "ligament",
                "[]".into(),
                "at least one [[ligament]] is required",
            ));
        }
        self.check_names(&rules)?;
        self.ligaments.iter().try_for_each(|l| check_ligament(l, &rules))?;
        self.contacts.iter().try_for_each(|c| check_contact(c, &rules))?;
        let attachments: Vec<_> = self
            .ligaments
            .iter()
            .map(|l| super::anatomy::Attachments { name: &l.name, tfs: l.tfs, tcs: l.tcs })
            .collect();
        super::anatomy::check_sides(&self.meta.side, &attachments, path)
    }

    /// Each ligament's and contact's name: letters, digits, '_' or '-', unique across both.
    fn check_names(&self, rules: &Rules) -> Result<()> {
        // Labels are formatted only for an error, and an atlas has few names, each compared with
        // the ones before it: validation runs once per study sample, and must cost little.
        let names = || {
            let ligaments = self.ligaments.iter().enumerate().map(|(i, l)| (Entry::Indexed("ligament", i), &l.name));
            ligaments.chain(self.contacts.iter().enumerate().map(|(i, c)| (Entry::Indexed("contact", i), &c.name)))
        };
        for (k, (entry, name)) in names().enumerate() {
            let valid = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            let reason = if !valid {
                "names use letters, digits, '_' or '-' only"
            } else if names().take(k).any(|(_, earlier)| earlier == name) {
                "names must be unique across ligaments and contacts"
            } else {
                continue;
            };
            return Err(rules.bad(entry, "name", format!("{name:?}"), reason));
        }
        Ok(())
    }
}

/// The entry an atlas refusal names, formatted only when there is one.
#[derive(Clone, Copy)]
enum Entry<'a> {
    /// A table by its header: `[meta]`, `atlas`.
    Table(&'static str),
    /// The i-th entry of a list: `ligament[2]`.
    Indexed(&'static str, usize),
    /// An element by its name: `ligament "ATT"`.
    Named(&'static str, &'a str),
}

impl std::fmt::Display for Entry<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Entry::Table(t) => f.write_str(t),
            Entry::Indexed(kind, i) => write!(f, "{kind}[{i}]"),
            Entry::Named(kind, name) => write!(f, "{kind} {name:?}"),
        }
    }
}

/// The atlas file's rules, each refusal naming the file.
struct Rules<'a> {
    path: &'a Path,
}

impl Rules<'_> {
    fn bad(&self, entry: Entry, field: &str, value: String, reason: &str) -> Error {
        Error::Invalid {
            path: self.path.to_path_buf(),
            entry: entry.to_string(),
            field: field.to_string(),
            value,
            reason: reason.to_string(),
        }
    }

    /// Every value finite; a vector's field is named with its index.
    fn finite(&self, entry: Entry, field: &str, values: &[f64]) -> Result<()> {
        for (k, v) in values.iter().enumerate() {
            if !v.is_finite() {
                let field = if values.len() > 1 { format!("{field}[{k}]") } else { field.to_string() };
                return Err(self.bad(entry, &field, v.to_string(), "must be a finite number"));
            }
        }
        Ok(())
    }

    /// Lengths [mm]: finite and within MAX_COORDINATE_MM.
    fn length(&self, entry: Entry, field: &str, values: &[f64]) -> Result<()> {
        self.finite(entry, field, values)?;
        match values.iter().position(|v| v.abs() > MAX_COORDINATE_MM) {
            Some(k) => {
                let field = if values.len() > 1 { format!("{field}[{k}]") } else { field.to_string() };
                Err(self.bad(
                    entry,
                    &field,
                    format!("{:?}", values[k]),
                    "must be within ±10000 mm (the atlas is in mm)",
                ))
            }
            None => Ok(()),
        }
    }
}

/// A ligament's attachments, law and reference strain, and slack lengths that are not degenerate
/// in 3D or in the sagittal plane.
fn check_ligament(l: &LigamentSpec, rules: &Rules) -> Result<()> {
    let entry = Entry::Named("ligament", &l.name);
    rules.length(entry, "tfs", &l.tfs)?;
    rules.length(entry, "tcs", &l.tcs)?;
    rules.finite(entry, "A", &[l.a])?;
    rules.finite(entry, "B", &[l.b])?;
    if l.a <= 0.0 {
        return Err(rules.bad(entry, "A", l.a.to_string(), "must be > 0 N"));
    }
    if l.b <= 0.0 {
        return Err(rules.bad(entry, "B", l.b.to_string(), "must be > 0"));
    }
    if l.reference_strain.is_nan() || l.reference_strain.abs() > MAX_REFERENCE_STRAIN {
        return Err(rules.bad(
            entry,
            "reference_strain",
            l.reference_strain.to_string(),
            &format!("must be a strain (a fraction) within ±{MAX_REFERENCE_STRAIN}"),
        ));
    }
    let l3 = l.slack_length_3d();
    if l3 < MIN_SLACK_LENGTH_MM {
        return Err(rules.bad(
            entry,
            "tcs",
            format!("{:?}", l.tcs),
            &format!(
                "3D slack length {l3:e} mm is degenerate (tfs and tcs coincide; need >= {MIN_SLACK_LENGTH_MM} mm)"
            ),
        ));
    }
    let l2 = l.slack_length_2d();
    if l2 < MIN_SLACK_LENGTH_MM {
        return Err(rules.bad(entry, "tcs", format!("{:?}", l.tcs), &format!(
                "planar slack length {l2:e} mm is degenerate (the ligament is perpendicular to the sagittal plane; need >= {MIN_SLACK_LENGTH_MM} mm)"
            )));
    }
    Ok(())
}

/// A contact's spheres (female r_a > male r_b > 0), material, and no penetration at neutral.
fn check_contact(c: &ContactSpec, rules: &Rules) -> Result<()> {
    let entry = Entry::Named("contact", &c.name);
    rules.length(entry, "tfs_center", &c.tfs_center)?;
    rules.length(entry, "tcs_center", &c.tcs_center)?;
    rules.length(entry, "tfs_radius", &[c.tfs_radius])?;
    rules.length(entry, "tcs_radius", &[c.tcs_radius])?;
    rules.finite(entry, "E", &[c.e])?;
    rules.finite(entry, "nu", &[c.nu])?;
    if c.tcs_radius <= 0.0 {
        return Err(rules.bad(entry, "tcs_radius", c.tcs_radius.to_string(), "the male sphere needs r_b > 0 mm"));
    }
    if c.tfs_radius <= c.tcs_radius {
        return Err(rules.bad(
            entry,
            "tfs_radius",
            c.tfs_radius.to_string(),
            &format!("the female sphere needs r_a > r_b = {} mm", c.tcs_radius),
        ));
    }
    if c.e <= 0.0 {
        return Err(rules.bad(entry, "E", c.e.to_string(), "must be > 0 MPa"));
    }
    if !(0.0..0.5).contains(&c.nu) {
        return Err(rules.bad(entry, "nu", c.nu.to_string(), "must satisfy 0 <= nu < 0.5"));
    }
    let delta = c.neutral_penetration();
    if delta > NEUTRAL_PENETRATION_TOL_MM {
        return Err(rules.bad(
            entry,
            "tcs_center",
            format!("{:?}", c.tcs_center),
            &format!("the spheres penetrate by {delta:e} mm at neutral; the model must be unloaded there"),
        ));
    }
    Ok(())
}

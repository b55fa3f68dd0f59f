//! Named atlas parameters such as `PTT.tfs.y`, `medial.tcs_radius` or `ATT.A`, for modifications
//! (the paper's simulation #3 moves `PTT.tfs.y` by +1 mm) and, later, studies.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::atlas::Atlas;
use crate::error::{Error, Result};

/// Which number of an atlas entry a path names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Ligament attachment on the TFS, coordinate 0..3 (x, y, z).
    Tfs(usize),
    /// Ligament attachment on the TCS, coordinate 0..3.
    Tcs(usize),
    /// Literature stiffness coefficient A \[N\].
    A,
    /// Literature stiffness exponent B [–].
    B,
    /// Strain at the neutral pose ε₀ (a fraction).
    ReferenceStrain,
    /// Female sphere centre, coordinate 0..3.
    TfsCenter(usize),
    /// Male sphere centre, coordinate 0..3.
    TcsCenter(usize),
    /// Female sphere radius r_a.
    TfsRadius,
    /// Male sphere radius r_b.
    TcsRadius,
    /// Young's modulus E \[MPa\].
    E,
    /// Poisson's ratio ν.
    Nu,
}

/// `ENTRY.FIELD[.AXIS]`: one number of an atlas, addressed by name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParameterPath {
    /// The ligament or contact named.
    pub entry: String,
    /// Its number.
    pub field: Field,
    text: String,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl FromStr for ParameterPath {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split('.').collect();
        let axis = |a: &str| {
            AXES.iter().position(|x| *x == a).ok_or_else(|| format!("`{s}`: axis `{a}` is not one of x, y, z"))
        };
        let field = match parts.as_slice() {
            [_, "tfs", a] => Field::Tfs(axis(a)?),
            [_, "tcs", a] => Field::Tcs(axis(a)?),
            [_, "tfs_center", a] => Field::TfsCenter(axis(a)?),
            [_, "tcs_center", a] => Field::TcsCenter(axis(a)?),
            [_, "A"] => Field::A,
            [_, "B"] => Field::B,
            [_, "reference_strain"] => Field::ReferenceStrain,
            [_, "tfs_radius"] => Field::TfsRadius,
            [_, "tcs_radius"] => Field::TcsRadius,
            [_, "E"] => Field::E,
            [_, "nu"] => Field::Nu,
            _ => {
                return Err(format!(
                    "`{s}` is not a parameter path: use ENTRY.tfs.x|y|z, ENTRY.tcs.x|y|z, ENTRY.A, ENTRY.B, ENTRY.reference_strain, \
                     ENTRY.tfs_center.x|y|z, ENTRY.tcs_center.x|y|z, ENTRY.tfs_radius, ENTRY.tcs_radius, ENTRY.E or ENTRY.nu"
                ))
            }
        };
        Ok(ParameterPath { entry: parts[0].to_string(), field, text: s.to_string() })
    }
}

impl fmt::Display for ParameterPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl Serialize for ParameterPath {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

impl<'de> Deserialize<'de> for ParameterPath {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// A parameter path is written as its text: `ENTRY.FIELD[.AXIS]`.
impl schemars::JsonSchema for ParameterPath {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ParameterPath".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "pattern": r"^[^.]+\.(tfs|tcs|tfs_center|tcs_center)\.[xyz]$|^[^.]+\.(A|B|reference_strain|tfs_radius|tcs_radius|E|nu)$",
            "description": "An atlas number: ENTRY.tfs.x|y|z, ENTRY.tcs.x|y|z, ENTRY.A, ENTRY.B, ENTRY.reference_strain, ENTRY.tfs_center.x|y|z, ENTRY.tcs_center.x|y|z, ENTRY.tfs_radius, ENTRY.tcs_radius, ENTRY.E or ENTRY.nu"
        })
    }
}

impl ParameterPath {
    /// A mutable reference to the addressed number, or an error naming what is missing.
    fn slot<'a>(&self, atlas: &'a mut Atlas, path: &Path) -> Result<&'a mut f64> {
        let missing = |reason: String| Error::Invalid {
            path: path.to_path_buf(),
            entry: "parameter".into(),
            field: "parameter".into(),
            value: format!("{:?}", self.text),
            reason,
        };
        if let Some(l) = atlas.ligaments.iter_mut().find(|l| l.name == self.entry) {
            return match self.field {
                Field::Tfs(k) => Ok(&mut l.tfs[k]),
                Field::Tcs(k) => Ok(&mut l.tcs[k]),
                Field::A => Ok(&mut l.a),
                Field::B => Ok(&mut l.b),
                Field::ReferenceStrain => Ok(&mut l.reference_strain),
                _ => {
                    Err(missing(format!("`{}` is a ligament; it has tfs, tcs, A, B and reference_strain", self.entry)))
                }
            };
        }
        if let Some(c) = atlas.contacts.iter_mut().find(|c| c.name == self.entry) {
            return match self.field {
                Field::TfsCenter(k) => Ok(&mut c.tfs_center[k]),
                Field::TcsCenter(k) => Ok(&mut c.tcs_center[k]),
                Field::TfsRadius => Ok(&mut c.tfs_radius),
                Field::TcsRadius => Ok(&mut c.tcs_radius),
                Field::E => Ok(&mut c.e),
                Field::Nu => Ok(&mut c.nu),
                _ => Err(missing(format!(
                    "`{}` is a contact; it has tfs_center, tcs_center, tfs_radius, tcs_radius, E and nu",
                    self.entry
                ))),
            };
        }
        Err(missing(format!("the atlas has no ligament or contact named `{}`", self.entry)))
    }

    /// The addressed value; `path` names the file that asked, for errors.
    pub fn get(&self, atlas: &Atlas, path: &Path) -> Result<f64> {
        let mut copy = atlas.clone();
        self.slot(&mut copy, path).map(|v| *v)
    }

    /// Sets the addressed value (the caller re-validates the atlas).
    pub fn set(&self, atlas: &mut Atlas, value: f64, path: &Path) -> Result<()> {
        *self.slot(atlas, path)? = value;
        Ok(())
    }

    /// Adds `delta` to the addressed value (the caller re-validates the atlas).
    pub fn shift(&self, atlas: &mut Atlas, delta: f64, path: &Path) -> Result<()> {
        *self.slot(atlas, path)? += delta;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_forms() {
        let p: ParameterPath = "PTT.tfs.y".parse().unwrap();
        assert_eq!((p.entry.as_str(), p.field), ("PTT", Field::Tfs(1)));
        let p: ParameterPath = "medial.tcs_radius".parse().unwrap();
        assert_eq!(p.field, Field::TcsRadius);
        assert_eq!("ATT.A".parse::<ParameterPath>().unwrap().field, Field::A);
        assert!("PTT.tfs.w".parse::<ParameterPath>().unwrap_err().contains("axis `w`"));
        assert!("PTT".parse::<ParameterPath>().is_err());
    }
}

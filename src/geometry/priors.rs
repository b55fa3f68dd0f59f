//! Anatomical priors: published ligament lengths, in-vivo length changes through the sagittal
//! arc, cartilage thickness and the talar dome's radii, each with its source (`data/anatomy_priors.toml`, also
//! built into talus as [`Priors::bundled`]). What a plausible atlas is measured against.

use std::collections::HashSet;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{parse_toml, rule, Error, Result};

/// The bundled priors' file, relative to the repository.
pub(crate) const BUNDLED_PATH: &str = "data/anatomy_priors.toml";

/// The file's description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PriorsMeta {
    /// Its name.
    pub name: String,
    /// What it holds.
    #[serde(default)]
    pub description: String,
}

/// A ligament's published neutral length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LengthPrior {
    /// The atlas ligament it is compared with.
    pub ligament: String,
    /// Mean length \[mm\].
    pub mean_mm: f64,
    /// Its standard deviation \[mm\].
    pub sd_mm: f64,
    /// Specimens or subjects.
    pub n: u32,
    /// What was measured, and how.
    pub measured: String,
    /// Author, year, journal.
    pub source: String,
}

/// The end of the sagittal arc a length change is read at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum End {
    /// Maximal dorsiflexion (the sweep's most negative moment).
    Dorsi,
    /// Maximal plantarflexion (the sweep's most positive moment).
    Plantar,
}

impl End {
    /// `dorsi` or `plantar`, as outputs spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            End::Dorsi => "dorsi",
            End::Plantar => "plantar",
        }
    }
}

/// A ligament's in-vivo length change from neutral to one end of the arc, as a fraction of its
/// neutral length; its sign is required of a plausible atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LengthChangePrior {
    /// The atlas ligament.
    pub ligament: String,
    /// The end of the arc.
    pub end: End,
    /// Mean change (length at the end / length at neutral − 1).
    pub mean: f64,
    /// Its standard deviation (how it was taken is in `measured`).
    pub sd: f64,
    /// Subjects.
    pub n: u32,
    /// What was measured, and how the SD was taken.
    pub measured: String,
    /// Author, year, journal.
    pub source: String,
}

/// A cartilage layer's published mean thickness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CartilagePrior {
    /// The bone it covers (`talus`, `tibia`).
    pub bone: String,
    /// Mean thickness \[mm\].
    pub mean_mm: f64,
    /// Its standard deviation \[mm\].
    pub sd_mm: f64,
    /// Specimens.
    pub n: u32,
    /// What was measured, and how.
    pub measured: String,
    /// Author, year, journal.
    pub source: String,
}

/// A sagittal radius of curvature of the talar dome, compared with a contact pair's male
/// (TCS) sphere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RadiusPrior {
    /// The atlas contact pair (`medial`, `lateral`).
    pub contact: String,
    /// The section of the dome measured (`anterior`, `posterior`).
    pub region: String,
    /// Mean radius \[mm\].
    pub mean_mm: f64,
    /// Its standard deviation \[mm\].
    pub sd_mm: f64,
    /// Subjects.
    pub n: u32,
    /// What was measured, and how.
    pub measured: String,
    /// Author, year, journal.
    pub source: String,
}

/// A priors file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Priors {
    /// Its description.
    pub meta: PriorsMeta,
    /// Neutral lengths.
    #[serde(default)]
    pub length: Vec<LengthPrior>,
    /// Length changes through the arc.
    #[serde(default)]
    pub length_change: Vec<LengthChangePrior>,
    /// Cartilage layers.
    #[serde(default)]
    pub cartilage: Vec<CartilagePrior>,
    /// Radii of curvature of the talar dome.
    #[serde(default)]
    pub radius: Vec<RadiusPrior>,
}

impl Priors {
    /// The priors built into talus (the repository's `data/anatomy_priors.toml`), parsed once.
    pub fn bundled() -> &'static Priors {
        static BUNDLED: std::sync::OnceLock<Priors> = std::sync::OnceLock::new();
        BUNDLED.get_or_init(|| {
            let text = include_str!("../../data/anatomy_priors.toml");
            Priors::from_toml_str(text, Path::new(BUNDLED_PATH)).expect("the bundled priors are valid")
        })
    }

    /// Reads and checks a priors file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Priors> {
        let path = path.as_ref();
        Priors::from_toml_str(&crate::io::read_text(path, "priors TOML")?, path)
    }

    /// Parses and checks priors TOML; `path` names errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Priors> {
        let priors: Priors = parse_toml(text, path, "priors TOML")?;
        priors.validate(path)?;
        Ok(priors)
    }

    /// Every mean finite, every SD > 0, every n ≥ 1 and every source given; one prior per
    /// ligament (and end).
    fn validate(&self, path: &Path) -> Result<()> {
        let bad = |entry: String, field: &str, value: String, reason: &str| {
            Error::invalid(path, &entry, field, value, reason)
        };
        let check = |entry: String, mean: f64, sd: f64, n: u32, source: &str| -> Result<()> {
            if !mean.is_finite() {
                return Err(bad(entry, "mean", mean.to_string(), "must be finite"));
            }
            if !rule::positive(sd) {
                return Err(bad(entry, "sd", sd.to_string(), rule::POSITIVE));
            }
            if n == 0 {
                return Err(bad(entry, "n", "0".into(), "must be >= 1"));
            }
            if source.trim().is_empty() {
                return Err(bad(entry, "source", "\"\"".into(), "every prior names its source"));
            }
            Ok(())
        };
        let mut seen = HashSet::new();
        for (k, p) in self.length.iter().enumerate() {
            check(format!("length[{k}]"), p.mean_mm, p.sd_mm, p.n, &p.source)?;
            if !seen.insert((p.ligament.as_str(), None)) {
                return Err(bad(format!("length[{k}]"), "ligament", format!("{:?}", p.ligament), "appears twice"));
            }
        }
        for (k, p) in self.length_change.iter().enumerate() {
            check(format!("length_change[{k}]"), p.mean, p.sd, p.n, &p.source)?;
            if p.mean == 0.0 {
                return Err(bad(format!("length_change[{k}]"), "mean", "0".into(), "a change needs a sign"));
            }
            if !seen.insert((p.ligament.as_str(), Some(p.end))) {
                return Err(bad(
                    format!("length_change[{k}]"),
                    "ligament",
                    format!("{:?} at end {:?}", p.ligament, p.end.as_str()),
                    "appears twice",
                ));
            }
        }
        for (k, p) in self.cartilage.iter().enumerate() {
            check(format!("cartilage[{k}]"), p.mean_mm, p.sd_mm, p.n, &p.source)?;
        }
        for (k, p) in self.radius.iter().enumerate() {
            check(format!("radius[{k}]"), p.mean_mm, p.sd_mm, p.n, &p.source)?;
        }
        Ok(())
    }

    /// The combined thickness of the cartilage layers \[mm\] (talar + tibial), if any are given:
    /// what a Hertz pair's penetration, the layers' compression, cannot exceed.
    pub(crate) fn cartilage_mm(&self) -> Option<f64> {
        (!self.cartilage.is_empty()).then(|| self.cartilage.iter().map(|c| c.mean_mm).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_priors_cite_a_source_for_every_number() {
        let p = Priors::bundled();
        let names: Vec<&str> = p.length.iter().map(|l| l.ligament.as_str()).collect();
        assert_eq!(names, ["ATT", "TC", "PTT", "ATF", "CF", "PTF"]);
        assert_eq!(p.length_change.len(), 4);
        // de Asla et al. 2009: ATF 16.3 -> 20.8 mm into plantarflexion, CF 28.0 -> 26.6 mm.
        let atf = p.length_change.iter().find(|c| c.ligament == "ATF" && c.end == End::Plantar).unwrap();
        assert!((atf.mean - (20.8 / 16.3 - 1.0)).abs() < 1e-4);
        let cf = p.length_change.iter().find(|c| c.ligament == "CF" && c.end == End::Plantar).unwrap();
        assert!((cf.mean - (26.6 / 28.0 - 1.0)).abs() < 1e-4);
        assert!((p.cartilage_mm().unwrap() - 2.26).abs() < 1e-12);
        assert_eq!(p.radius.len(), 4);
    }

    #[test]
    fn a_prior_without_a_source_or_with_a_zero_sd_is_refused() {
        let text = |sd: &str, source: &str| {
            format!(
                "[meta]\nname = \"x\"\n[[length]]\nligament = \"CF\"\nmean_mm = 28.0\nsd_mm = {sd}\nn = 4\nmeasured = \"m\"\nsource = \"{source}\"\n"
            )
        };
        let err = |t: String| Priors::from_toml_str(&t, Path::new("p.toml")).unwrap_err().to_string();
        assert!(Priors::from_toml_str(&text("2.9", "de Asla 2009"), Path::new("p.toml")).is_ok());
        let e = err(text("0", "de Asla 2009"));
        assert!(e.contains("p.toml") && e.contains("length[0]") && e.contains("sd"), "{e}");
        let e = err(text("2.9", " "));
        assert!(e.contains("source") && e.contains("names its source"), "{e}");
    }
}

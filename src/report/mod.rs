//! What a person reads of a run or a study: the figures (SVG and PNG, the paper's Figs. 3–12
//! and the study's charts), report.md, the text the CLI prints, and the user's measurements
//! beside the model. Drawn from the files [`crate::formats`] writes, never recomputed.

#[cfg(feature = "plots")]
pub mod figures;
#[cfg(feature = "plots")]
pub(crate) mod glyphs;
pub mod markdown;
pub mod measured;
pub(crate) mod reduction;
pub mod spatial;
pub mod text;

use std::path::{Path, PathBuf};

use crate::error::Result;
#[cfg(feature = "plots")]
use crate::formats::read_summary;

/// Draws the figures and writes the reports of a results folder from its files: its spatial
/// sweeps' (spatial/figures/, spatial/report.md) where it has spatial/summary.json, its planar
/// simulations' (figures/, report.md, with its measurements `measured.csv`, if any, against
/// `simulation`, default the first that spans them) where it has summary.json. Err where it has
/// neither.
#[cfg(feature = "plots")]
pub fn plot(dir: &Path, simulation: Option<&str>) -> Result<Vec<Drawn>> {
    let mut drawn = Vec::new();
    let spatial = crate::formats::read_spatial_summary(dir)?;
    if let Some(summary) = &spatial {
        let folder = dir.join(crate::experiment::spatial::FOLDER);
        let figures = figures::draw_spatial(&folder, summary)?;
        spatial::write_report(&folder, summary, &figures)?;
        drawn.extend(figures.into_iter().map(|figure| Drawn::in_folder(&folder, figure)));
    }
    if !dir.join("summary.json").is_file() && spatial.is_some() {
        return Ok(drawn);
    }
    let summary = read_summary(dir)?;
    let overlay = measured::Overlay::load(dir, &summary, simulation)?;
    let figures = figures::draw_all(dir, &summary, overlay.as_ref())?;
    markdown::write_report(dir, &summary, &figures, overlay.as_ref())?;
    drawn.extend(figures.into_iter().map(|figure| Drawn::in_folder(dir, figure)));
    Ok(drawn)
}

/// A figure drawn into a results folder: where its two files are, and what it shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Drawn {
    /// The figure's path without its extension: `.svg` and `.png` exist beside each other.
    pub path: PathBuf,
    /// The stem, the paper figure it stands for and its caption.
    pub figure: markdown::FigureFile,
}

impl Drawn {
    /// A figure drawn under `folder`/figures/.
    #[cfg(feature = "plots")]
    fn in_folder(folder: &Path, figure: markdown::FigureFile) -> Drawn {
        Drawn { path: folder.join("figures").join(&figure.stem), figure }
    }

    /// One of its two files: `svg` or `png`.
    pub fn file(&self, extension: &str) -> PathBuf {
        let mut name = self.path.clone().into_os_string();
        name.push(".");
        name.push(extension);
        name.into()
    }
}

/// Without the `plots` feature there are no figures to draw: an error that says so.
#[cfg(not(feature = "plots"))]
pub fn plot(dir: &Path, _simulation: Option<&str>) -> Result<Vec<Drawn>> {
    Err(crate::error::Error::invalid(
        dir,
        "figures",
        "features",
        "no `plots`".into(),
        "figures need talus built with the `plots` feature (on by default); run without figures",
    ))
}

/// Draws a study's figures (with the `plots` feature; without it, none).
pub fn draw_study(out: &Path, summary: &crate::studies::StudySummary) -> Result<()> {
    #[cfg(feature = "plots")]
    figures::draw_study(out, summary)?;
    #[cfg(not(feature = "plots"))]
    let _ = (out, summary);
    Ok(())
}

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

use std::path::Path;

use crate::error::Result;
#[cfg(feature = "plots")]
use crate::formats::read_summary;

/// Draws the figures and writes report.md of a results folder from its files, with its
/// measurements (`measured.csv`, if any) against `simulation` (default: the first that spans
/// them).
#[cfg(feature = "plots")]
pub fn plot(dir: &Path, simulation: Option<&str>) -> Result<Vec<markdown::FigureFile>> {
    let summary = read_summary(dir)?;
    let overlay = measured::Overlay::load(dir, &summary, simulation)?;
    let figures = figures::draw_all(dir, &summary, overlay.as_ref())?;
    markdown::write_report(dir, &summary, &figures, overlay.as_ref())?;
    Ok(figures)
}

/// Without the `plots` feature there are no figures to draw: an error that says so.
#[cfg(not(feature = "plots"))]
pub fn plot(dir: &Path, _simulation: Option<&str>) -> Result<Vec<markdown::FigureFile>> {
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

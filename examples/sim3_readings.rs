//! Prints every reading of the paper's simulation #3 on the three bundled atlases and what it gives
//! at the plantarflexion end (+5 N·m) against simulation #2: PTT's force, how much shorter its
//! slack length would have to be to engage, and the change of θ and of the forces.
//!
//! `cargo run --release --example sim3_readings`

use std::path::Path;

use talus::experiment::Experiment;

#[path = "sim3/readings.rs"]
mod readings;
use readings::sim3_readings;
use talus::geometry::atlas::Atlas;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let experiment = Experiment::from_file(root.join("experiments/paper.toml"))?;
    println!("| atlas | moved | shift [mm] | slack length | (A, B) | PTT force [N] | PTT shortfall [mm] | Δθ vs #2 [deg] | max ΔF vs #2 [N] |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for file in
        ["borucka2019.toml", "borucka2019-identified.toml", "borucka2019-map.toml", "borucka2019-plausible.toml"]
    {
        let atlas = Atlas::from_file(root.join("atlas_geometry").join(file))?;
        for r in sim3_readings(&experiment, &atlas, "sim2")? {
            println!(
                "| {file} | PTT.{}.y | {:+} | {} | {} | {} | {:.2} | {:.1e} | {:.1e} |",
                r.attachment,
                r.shift_mm,
                if r.slack_kept { "kept" } else { "recomputed" },
                if r.refitted { "refitted" } else { "kept" },
                r.ptt_force_n,
                r.ptt_shortfall_mm,
                r.delta_theta_deg,
                r.delta_force_n
            );
        }
    }
    Ok(())
}

//! The statics campaign at any size: `cargo run --release --example statics_campaign --
//! ATLAS SIGMA_MM COUNT [SEED]`. Each perturbed atlas runs through experiments/paper.toml, and
//! every load is judged against the independent reduced scan of tests/integration/support/.
#[path = "../tests/integration/support/campaign.rs"]
mod campaign;
#[path = "../tests/integration/support/reduced_scan.rs"]
mod reduced_scan;

use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: statics_campaign ATLAS SIGMA_MM COUNT [SEED]");
        std::process::exit(2);
    }
    let (sigma, count) = (args[2].parse().expect("SIGMA_MM"), args[3].parse().expect("COUNT"));
    let seed = args.get(4).map_or(7, |s| s.parse().expect("SEED"));
    let start = std::time::Instant::now();
    let t = campaign::campaign(Path::new("experiments/paper.toml"), Path::new(&args[1]), sigma, seed, count);
    println!(
        "{} sigma {sigma} mm seed {seed}: {} atlases ({} refused), {} steps, {} accepted, {} with an equilibrium by the scan, \
         {} of them missed, {} without one; bad residuals {}, off the downhill path {}, unstable {}; {} bracketed, {} snap-throughs; \
         largest first roll {:.1} deg (atlas {}); reference unbalanced at {} grid points within 90 deg, {} beyond; {:.1} s",
        args[1], t.atlases, t.refused, t.steps, t.accepted, t.with_equilibrium, t.missed, t.without_equilibrium,
        t.bad_residual, t.off_path, t.unstable, t.bracketed, t.snaps, t.largest_first_roll_deg, t.largest_first_roll_atlas, t.unbalanced_within_90,
        t.unbalanced_beyond_90, start.elapsed().as_secs_f64()
    );
    for (i, what) in t.defects.iter().take(20) {
        println!("  atlas {i}: {what}");
    }
}

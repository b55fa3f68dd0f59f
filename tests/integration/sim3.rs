//! The paper's simulation #3 (PTT's TFS attachment +1 mm in y) cannot show its plantarflexion
//! findings (ATT and contact forces lower, PTT and ATF higher) on any bundled atlas: in
//! every reading of the modification PTT is slack at the plantarflexion end, so the state
//! there is simulation #2's. `cargo run --release --example sim3_readings` prints the table.

use std::path::PathBuf;

use talus::experiment::Experiment;

#[path = "../../examples/sim3/readings.rs"]
mod readings;
use readings::sim3_readings;
use talus::geometry::atlas::Atlas;

#[test]
fn every_reading_of_simulation_3_leaves_ptt_slack_at_the_plantarflexion_end() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let experiment = Experiment::from_file(root.join("experiments/paper.toml")).unwrap();
    for file in
        ["borucka2019.toml", "borucka2019-identified.toml", "borucka2019-map.toml", "borucka2019-plausible.toml"]
    {
        let atlas = Atlas::from_file(root.join("atlas_geometry").join(file)).unwrap();
        let readings = sim3_readings(&experiment, &atlas, "sim2").unwrap();
        assert_eq!(readings.len(), 16, "tfs/tcs x +-1 mm x slack kept or not x (A, B) refitted or not");
        for r in &readings {
            // Slack by millimetres, not by rounding: no nearby geometry engages it.
            assert_eq!(r.ptt_force_n, 0.0, "{file}: {r:?}");
            assert!(r.ptt_shortfall_mm > 2.0, "{file}: {r:?}");
            // With PTT slack, only the other ligaments and the contact hold the joint: where
            // they are unchanged (slack recomputed or (A, B) kept), so is the state.
            assert!(r.delta_theta_deg.abs() < 1e-9 && r.delta_force_n < 1e-7, "{file}: {r:?}");
        }
        let shortest = readings.iter().map(|r| r.ptt_shortfall_mm).fold(f64::INFINITY, f64::min);
        println!("{file}: PTT slack at +5 N*m in all 16 readings, by {shortest:.2} mm at least");
    }
}

//! A loop for profilers (`valgrind --tool=callgrind`): `cargo run --release --example profile_calibration [N]`.
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let atlas = talus::geometry::atlas::Atlas::from_file(std::path::Path::new("atlas_geometry/borucka2019.toml"))
        .expect("atlas");
    let settings = talus::calibration::CalibrationSettings::default();
    for _ in 0..n {
        std::hint::black_box(talus::calibration::calibrate(&atlas, &settings).expect("calibration"));
    }
}

use nalgebra::Vector2;
use talus::model::{cable::Cable, contact::Contact, law::Law};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{angle_sweep, sweep, AngleSweepSpec, SweepSpec};
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    // cable 1 over the rolling centre: TFS (0, 30), TCS at angle 90+a0 deg from x...
    let d = a[0].to_radians();
    let b1 = Vector2::new(-(20.0) * (d).sin(), -20.0 * d.cos());
    let model = PlanarModel {
        cables: vec![
            Cable::new("OVER", Vector2::new(0.0, 30.0), b1, Law::Funk, [a[1], a[2]]),
            Cable::new("SIDE", Vector2::new(-30.0, 0.0), Vector2::new(-20.0, 5.0), Law::Funk, [a[3], a[4]]),
        ],
        contacts: vec![Contact::new("ball", Vector2::zeros(), Vector2::zeros(), 20.0, 19.99, 10.0, 0.46)],
    };
    let s =
        angle_sweep(&model, &AngleSweepSpec { from_deg: -40.0, to_deg: 40.0, steps: 81 }, &EquilibriumSolver::new());
    for p in s.points.iter().step_by(2) {
        println!(
            "{:6.1} deg  M {:10.4} stable {:?} {:?}",
            -p.q[0].to_degrees(),
            p.m_ext_nm,
            p.stability.map(|s| s.stable()),
            p.reason
        );
    }
    let ms = sweep(&model, &SweepSpec { from_nm: a[5], to_nm: a[6], steps: 41 }, &EquilibriumSolver::new());
    for p in &ms.points {
        print!("{:.2}:{:.1}{} ", p.m_ext_nm, -p.q[0].to_degrees(), if p.accepted { "" } else { "X" });
    }
    println!("\nsnaps {:?}", ms.snaps);
}

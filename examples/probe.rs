use beamopt::model::config::{Method, SolverConfig};
use beamopt::model::reference::CaseStudy;
use beamopt::model::solve::solve;
fn main() {
    let cs = CaseStudy::default();
    let (beam, scene) = (cs.beam(), cs.scene());
    for m in Method::ALL {
        for n in [8, 16, 32, 64, 128, 256] {
            let cfg = SolverConfig {
                method: m,
                elements: n,
                tolerance: std::env::var("TOL").map(|v| v.parse().unwrap()).unwrap_or(1e-12),
                ..SolverConfig::default()
            };
            let t = std::time::Instant::now();
            let reps = 20;
            let mut sol = None;
            for _ in 0..reps {
                sol = Some(solve(&beam, &scene, &cfg));
            }
            let dt = t.elapsed().as_secs_f64() / reps as f64;
            match sol.unwrap() {
                Ok(s) => {
                    let tip = s.tip();
                    println!("{:?} n={n:4} tip=({:.10e},{:.10e}) ang={:.6} it={} sub={} stable={} ev={} t={:.3}ms res={:.1e}", m, tip.x, tip.z, tip.angle_deg, s.diagnostics.newton_iterations, s.diagnostics.subdivisions, s.diagnostics.stable, s.events.len(), dt*1e3, s.diagnostics.max_residual);
                }
                Err(e) => println!("{:?} n={n} error {e}", m),
            }
        }
    }
}

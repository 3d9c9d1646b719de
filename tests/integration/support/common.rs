//! Shared builders and reference solutions for the solver tests, and the command line's
//! helpers: running the binary, example documents, scratch directories.

use beamopt::model::beam::{Beam, Layer, Magnetization, Segment};
use beamopt::model::config::{Method, SolverConfig};
use beamopt::model::scene::{MagneticField, Scene, Stage};

pub fn layer(youngs_modulus: f64, thickness: f64) -> Layer {
    Layer {
        material: "m".into(),
        thickness,
        youngs_modulus,
        density: None,
        electrostriction: None,
        magnetization: None,
    }
}

/// A one-segment homogeneous beam of length `length`, width 1 and bending stiffness `ei`.
pub fn uniform_beam(length: f64, ei: f64) -> Beam {
    let t: f64 = 0.01;
    Beam {
        width: 1.0,
        clamp_angle: 0.0,
        segments: vec![Segment { length, layers: vec![layer(12.0 * ei / t.powi(3), t)] }],
    }
}

/// The same beam with a magnetised layer of remanence `remanence` along `angle` (body frame).
pub fn magnetised_beam(length: f64, ei: f64, remanence: f64, angle: f64) -> Beam {
    let mut beam = uniform_beam(length, ei);
    beam.segments[0].layers[0].magnetization = Some(Magnetization { remanence, angle });
    beam
}

pub fn scene() -> Scene {
    Scene {
        magnetic_field: MagneticField::default(),
        electric_field: 0.0,
        tip_force: [0.0, 0.0],
        tip_moment: 0.0,
        gravity: [0.0, 0.0],
        sequence: Scene::default_sequence(),
    }
}

pub fn staged(mut scene: Scene, mechanical_steps: usize) -> Scene {
    scene.sequence[0] = Stage { steps: mechanical_steps, ..scene.sequence[0].clone() };
    scene
}

pub fn config(method: Method, elements: usize) -> SolverConfig {
    // A fixed mesh: these tests measure the discretisations themselves.
    SolverConfig {
        method,
        elements,
        tolerance: 1e-13,
        path_tolerance: None,
        refine_tolerance: 0.0,
        final_refinements: 0,
        ..SolverConfig::default()
    }
}

/// Tip (x, z) of the cantilever elastica θ'' = α cos θ (downward tip load, α = PL²/EI, L = 1),
/// by shooting from the tip with RK4 on a fine grid: an independent reference.
pub fn elastica_tip(alpha: f64) -> (f64, f64, f64) {
    let integrate = |phi: f64| {
        // Backwards from the tip: y = (θ, θ', x_from_tip, z_from_tip); ds = −h.
        let steps = 20_000;
        let h = -1.0 / steps as f64;
        let f = |y: [f64; 4]| [y[1], alpha * y[0].cos(), y[0].cos(), y[0].sin()];
        let mut y = [phi, 0.0, 0.0, 0.0];
        for _ in 0..steps {
            let k1 = f(y);
            let k2 = f(add(y, k1, 0.5 * h));
            let k3 = f(add(y, k2, 0.5 * h));
            let k4 = f(add(y, k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        y
    };
    // θ(0)(φ) is monotone in φ on (−π/2, 0]: bisection.
    let (mut lo, mut hi) = (-std::f64::consts::FRAC_PI_2 + 1e-12, 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if integrate(mid)[0] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let phi = 0.5 * (lo + hi);
    let y = integrate(phi);
    // Positions from the clamp: tip minus the (negative-direction) integral.
    (-y[2], -y[3], phi)
}

fn add(y: [f64; 4], k: [f64; 4], h: f64) -> [f64; 4] {
    [y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2], y[3] + h * k[3]]
}

/// Runs the real `beamopt` binary with `args`, writing `stdin` to its standard input.
pub fn run_beamopt(args: &[&str], stdin: &str) -> std::process::Output {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    child.stdin.take().expect("stdin").write_all(stdin.as_bytes()).expect("stdin written");
    child.wait_with_output().expect("the binary ends")
}

/// The standard error of a finished command, as text.
pub fn stderr_of(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A document of `examples/`.
pub fn example_document(name: &str) -> serde_json::Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("example")).expect("JSON")
}

/// `beamopt ARGS` with `document` on standard input.
pub fn run(args: &[&str], document: &serde_json::Value) -> std::process::Output {
    run_beamopt(args, &document.to_string())
}

/// A fresh, empty directory of its own under the system's temporary directory.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "beamopt-test-{name}-{}-{}",
        std::process::id(),
        uuid::Uuid::new_v4().simple()
    ));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

/// The M-shape problem made small: `population` designs for `generations` generations, at most
/// half of them the example's initial designs.
pub fn small_problem(population: u64, generations: u64) -> serde_json::Value {
    let mut document = example_document("m-shape.json");
    document["algorithm"]["population"] = population.into();
    document["algorithm"]["generations"] = generations.into();
    if let Some(initial) = document["algorithm"]["initial"].as_array_mut() {
        initial.truncate(population as usize / 2);
    }
    document
}

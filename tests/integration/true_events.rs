//! Events are claims about the physics: a `snap` or a `bifurcation` is reported only where the
//! beam really passes a critical point. These designs once reported snaps that the beam does not
//! make (checked by following their paths in fine steps): a convex curl whose increments were
//! too coarse for its speed, and front designs of `beamopt optimize examples/ramp.json --seed 11`
//! that pass close to a limit point, stably, where the coarse path mesh saw one; and a fast swing
//! that one step count once jumped onto a neighbouring branch without any event.

use serde_json::{json, Value};

fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/events/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("JSON")
}

fn simulate(document: &Value) -> Value {
    let result = beamopt::model::simulate::simulate_json(document).expect("the design solves");
    serde_json::to_value(&result).expect("serialisable")
}

fn events(result: &Value) -> Vec<String> {
    result["events"]
        .as_array()
        .expect("events")
        .iter()
        .map(|e| format!("{} at {}/{}: {}", e["kind"], e["stage"], e["fraction"], e["detail"]))
        .collect()
}

/// The tip of `result` as (x, z, angle in rad).
fn tip(result: &Value) -> [f64; 3] {
    let t = &result["tip"];
    let number = |k: &str| t[k].as_f64().expect("number");
    [number("x"), number("z"), number("angle_deg").to_radians()]
}

/// `document` with every stage's steps multiplied by `factor` (the default sequence written out).
fn in_finer_steps(document: &Value, factor: usize) -> Value {
    let mut finer = document.clone();
    finer["scene"]["sequence"] = json!([
        {"ramp": ["tip_force", "tip_moment", "gravity"], "steps": factor},
        {"ramp": ["magnetic_field"], "steps": 15 * factor},
        {"ramp": ["electric_field"], "steps": 15 * factor},
    ]);
    finer
}

#[test]
fn a_convex_curl_in_coarse_steps_does_not_snap() {
    // A uniform eigen-curvature curls the beam beyond 2π; the energy is convex (bending alone,
    // a negligible tip force), so there is nothing to snap through. Its tip turns by up to 0.93
    // rad per default increment, more than `max_step_angle`: every increment is halved once.
    let mut document = fixture("convex-curl.json");
    document["output"]["sensitivities"] = json!(["/scene/electric_field"]);
    let result = simulate(&document);
    assert!(events(&result).is_empty(), "{:#?}", events(&result));
    let [x, z, angle] = tip(&result);
    assert!(angle > 2.0 * std::f64::consts::PI, "curled through {angle} rad");
    assert_eq!(result["diagnostics"]["stable"], true);
    // The path in twenty times finer steps ends on the same state.
    let fine = simulate(&in_finer_steps(&document, 20));
    assert!(events(&fine).is_empty(), "{:#?}", events(&fine));
    let [xf, zf, af] = tip(&fine);
    assert!((x - xf).hypot(z - zf) < 1e-6 * 0.2 && (angle - af).abs() < 1e-6, "{x} {z} {angle}");
    // Its conditioning agrees: the loads barely soften the beam, nothing is nearly singular.
    let conditioning = &result["sensitivity_conditioning"];
    assert_eq!(conditioning["nearly_singular"], false, "{conditioning}");
    assert!(conditioning.get("last_event").is_none(), "{conditioning}");
    let ratio = conditioning["stiffness_ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");
}

#[test]
fn ramp_front_designs_that_pass_close_to_a_limit_point_do_not_snap() {
    // Front positions 20, 39, 52, 53, 54 and 99 of the seed-11 ramp run: the magnetic stage
    // swings them up continuously and stably, close to a limit point at 6.5–11.5 % of the field
    // (design 20's lowest eigenvalue on the eight-element path mesh came to −3.5e-7 there).
    for front in [20, 39, 52, 53, 54, 99] {
        let document = fixture(&format!("ramp-seed11-front-{front}.json"));
        let result = simulate(&document);
        assert!(events(&result).is_empty(), "design {front}: {:#?}", events(&result));
        assert_eq!(result["diagnostics"]["stable"], true, "design {front}");
        // Followed in four times finer steps the path ends on the same state: no jump was
        // skipped.
        let fine = simulate(&in_finer_steps(&document, 4));
        assert!(events(&fine).is_empty(), "design {front}: {:#?}", events(&fine));
        let ([x, z, angle], [xf, zf, af]) = (tip(&result), tip(&fine));
        let off = (x - xf).hypot(z - zf) / 0.03;
        assert!(off < 1e-5 && (angle - af).abs() < 1e-4, "design {front}: {off:e}·L");
    }
}

#[test]
fn a_fast_swing_is_followed_not_jumped_at_any_step_count() {
    // Front position 41 of the seed-11 ramp run swings by about 30° of tip angle within 1 % of
    // the magnetic field, close to a limit point (stiffness ratio near 2e-8) but stably. In 16
    // times finer steps one increment once converged 27° backwards onto a neighbouring stable
    // branch, with no event, and the beam ended curled to −211° instead of +51°. Every step
    // count must follow the same path to the same state.
    let document = fixture("ramp-seed11-front-41.json");
    let result = simulate(&document);
    let [x, z, angle] = tip(&result);
    for factor in [4, 16, 64] {
        let fine = simulate(&in_finer_steps(&document, factor));
        assert!(events(&fine).is_empty(), "×{factor}: {:#?}", events(&fine));
        let [xf, zf, af] = tip(&fine);
        let off = (x - xf).hypot(z - zf) / 0.03;
        assert!(off < 1e-6 && (angle - af).abs() < 1e-5, "×{factor}: {off:e}·L, {af} rad");
    }
}

//! The grid behind `LiftScript`'s constants: the scripted lift's lift success (mean of seeds
//! 1–3) for hold heights 2 mm below to 3 mm above the script's and closing angles ±0.1 around
//! it, on O1–O4. `cargo run --release -p sim --example lift_grid` (the default world, planar
//! locks); `OFF=1` for the joint rows (`planar_body_locks: false`).
use sim::*;
fn main() {
    let config = SimConfig { planar_body_locks: std::env::var("OFF").is_err(), ..SimConfig::default() };
    let objects = [ObjectSpec::o1(), ObjectSpec::o2(), ObjectSpec::o3(), ObjectSpec::o4()];
    for delta_mm in [-2.0f64, -1.0, 0.0, 1.0, 2.0, 3.0] {
        for dq1 in [-0.1f32, 0.0, 0.1] {
            let mut row = Vec::new();
            for object in &objects {
                let mut s = 0.0;
                for seed in 1..=3 {
                    let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::None);
                    let mut c = Controller::lift(&config, object);
                    if let Controller::Lift(script) = &mut c {
                        let hold =
                            config.slide_range_m[0] + (script.hold_action as f64 + 1.0) / 2.0 * (config.slide_range_m[1] - config.slide_range_m[0]);
                        script.hold_action = config.slide_action(hold + delta_mm / 1000.0) as f32;
                        script.closed[0] += dq1;
                    }
                    let mut obs = env.reset(seed);
                    for step in 0..1000 {
                        obs = env.step(&c.act(step, &obs)).obs;
                    }
                    s += env.episode_stats().lift_success_pct / 3.0;
                }
                row.push(format!("{s:5.1}"));
            }
            println!("delta={delta_mm:+} mm dq1={dq1:+}: O1..O4 {}", row.join(" "));
        }
    }
}

//! Scratch calibration of the authors' friction regularisation: step responses for a grid of
//! damping values (args: slide, MCP, PIP damping lists, comma-separated).
fn main() {
    let args: Vec<Vec<f64>> = std::env::args().skip(1).map(|a| a.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    for &s in &args[0] {
        for &m in &args[1] {
            for &p in &args[2] {
                let c = sim::SimConfig {
                    slide_friction_damping_ns_per_m: s,
                    mcp_friction_damping_nms_per_rad: m,
                    pip_friction_damping_nms_per_rad: p,
                    warmstart_joints: std::env::var("WARM").is_ok(),
                    solver_iterations: std::env::var("ITERS").map(|v| v.parse().unwrap()).unwrap_or(3),
                    ..sim::SimConfig::authors()
                };
                let r = sim::step_response(&c, 3.0);
                let f = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.2}"));
                let frac = |j: usize| (r[j].end - r[j].start) / (r[j].target - r[j].start);
                println!(
                    "slide {s} mcp {m} pip {p}: palm {:+.3}->{:+.3} ({:.0} %) 63 {} | MCP1 {} {} | PIP1 {} {} | MCP3 {} | PIP3 {} {}",
                    r[0].start,
                    r[0].end,
                    100.0 * frac(0),
                    f(r[0].t63_s),
                    f(r[1].t63_s),
                    f(r[1].t95_s),
                    f(r[2].t63_s),
                    f(r[2].t95_s),
                    f(r[5].t63_s),
                    f(r[6].t63_s),
                    f(r[6].t95_s)
                );
            }
        }
    }
}

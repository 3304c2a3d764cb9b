//! `cargo run --release -p ppo --example pendulum -- SEED STEPS`: the Pendulum proof, printing
//! progress (the CLI's `bench ppo-pendulum` does the same with nicer output).
fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let steps: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let cfg = ppo::pendulum::PendulumConfig::tuned();
    let t0 = std::time::Instant::now();
    let mut k = 0;
    let r = ppo::pendulum::train(&cfg, seed, steps, &mut |s, recent| {
        k += 1;
        if k % 10 == 0 {
            eprintln!("steps={s} recent_train_return={recent:.1}");
        }
    })
    .unwrap();
    println!("initial={:.1} seconds={:.1}", r.initial_mean_return, t0.elapsed().as_secs_f64());
    println!("mean_return={:.1}", r.mean_return);
}

//! `sim` (one episode with a chosen controller, as a per-step CSV trace) and `bench sim`
//! (µs per physics sub-step and control steps per second under the random controller).

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use experiment::Profile;
use sim::trace::CONTACT_COLUMNS;
use sim::{BallState, Controller, HandEnv, ObjectSpec, SimConfig, TactileMode, TRACE_COLUMNS};

#[derive(clap::Args)]
pub struct SimArgs {
    /// Study profile whose world to simulate (paper by default; lift-norm, lift-batch, lift-kl
    /// and lift-wide have lift's world). A policy that names its trial brings its own.
    #[arg(long, value_parser = super::profile_parser())]
    pub profile: Option<Profile>,
    /// Override one world parameter (any `SimConfig` field), e.g. `--world link_mass_kg=0.068`;
    /// repeatable.
    #[arg(long = "world", value_name = "KEY=VALUE")]
    pub world: Vec<String>,
    /// Print every joint's step response (time to 63 % and 95 % of a commanded step, as
    /// docs/specification.md §8 measures it on the authors' MuJoCo model) with and without joint friction, instead of
    /// a trace.
    #[arg(long)]
    pub step_response: bool,
    /// idle (hand up, fingers open), random (seeded uniform actions), lift (scripted grasp:
    /// lower, close, raise) or policy (a trained policy file, with --policy).
    #[arg(long, default_value = "lift")]
    pub controller: String,
    /// Policy file (safetensors) for `--controller policy`. A policy saved by `train
    /// --save-policy` or by a worker names its trial: its world, ball, tactile mode and episode
    /// length are then used, and a flag that contradicts them is an error.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Ball preset O1–O4 (default O1); the --mass … --rot-damping flags override its values.
    #[arg(long)]
    pub object: Option<String>,
    #[arg(long)]
    pub mass: Option<f64>,
    #[arg(long)]
    pub radius: Option<f64>,
    /// x spring stiffness (N/m).
    #[arg(long)]
    pub x_stiffness: Option<f64>,
    /// Viscous dampings: x and z (N·s/m), y rotation (N·m·s/rad).
    #[arg(long)]
    pub x_damping: Option<f64>,
    #[arg(long)]
    pub z_damping: Option<f64>,
    #[arg(long)]
    pub rot_damping: Option<f64>,
    /// Tactile mode of the observation: none, 3d (the default), normal or binary (the trace's
    /// pad columns are the 3D force in every mode).
    #[arg(long)]
    pub tactile: Option<String>,
    /// Seeds the reset noise and the random controller.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// CSV trace file (default: stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Initial ball centre x (m).
    #[arg(long, default_value_t = 0.0)]
    pub ball_x: f64,
    /// Initial ball centre z (m); default: resting on the floor (z = radius).
    #[arg(long)]
    pub ball_z: Option<f64>,
    /// Initial ball velocities: x, z (m/s), y rotation (rad/s).
    #[arg(long, default_value_t = 0.0)]
    pub ball_vx: f64,
    #[arg(long, default_value_t = 0.0)]
    pub ball_vz: f64,
    #[arg(long, default_value_t = 0.0)]
    pub ball_wy: f64,
    /// Simulated time (s; default 10 s = one episode of the paper's 1,000 steps of 10 ms).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// A trial's spec (JSON: experiment::TrialSpec, or `GET /api/trials/{id}`'s answer): the
    /// world, ball, tactile mode and episode length come from it, as in the trial's replays
    /// (which also use `--seed` 24301, experiment::replay::EVAL_SEED).
    #[arg(long, conflicts_with_all = ["object", "mass", "radius", "x_stiffness", "x_damping", "z_damping", "rot_damping", "tactile", "seconds"])]
    pub trial_spec: Option<PathBuf>,
    /// Coefficients of the trace's reward columns (default: C3's, (0.51, 0.49)).
    #[arg(long, default_value_t = 0.51)]
    pub c_r: f64,
    #[arg(long, default_value_t = 0.49)]
    pub c_l: f64,
}

#[derive(clap::Args)]
pub struct BenchSimArgs {
    /// Study profile whose world to measure.
    #[arg(long, default_value = "paper", value_parser = super::profile_parser())]
    pub profile: Profile,
    /// Physics sub-steps per control step (default: the profile's).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Override one world parameter (any `SimConfig` field), e.g. `--world solver_iterations=2`;
    /// repeatable.
    #[arg(long = "world", value_name = "KEY=VALUE")]
    pub world: Vec<String>,
    /// Ball preset O1–O4.
    #[arg(long, default_value = "O1")]
    pub object: String,
    /// Tactile modes to measure, comma-separated.
    #[arg(long, default_value = "none,3d")]
    pub tactile: String,
    /// Control steps measured per mode (episodes of 1,000 steps, resets included).
    #[arg(long, default_value_t = 20_000)]
    pub steps: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

fn object_from(a: &SimArgs) -> anyhow::Result<ObjectSpec> {
    let id = a.object.as_deref().unwrap_or("O1");
    let mut o = ObjectSpec::preset(id).with_context(|| format!("unknown object {id:?} (O1–O4)"))?;
    let overrides = [a.mass, a.radius, a.x_stiffness, a.x_damping, a.z_damping, a.rot_damping];
    if overrides.iter().any(Option::is_some) {
        o.id = format!("{}*", o.id);
    }
    o.mass_kg = a.mass.unwrap_or(o.mass_kg);
    o.radius_m = a.radius.unwrap_or(o.radius_m);
    o.x_stiffness_n_per_m = a.x_stiffness.unwrap_or(o.x_stiffness_n_per_m);
    o.x_damping_ns_per_m = a.x_damping.unwrap_or(o.x_damping_ns_per_m);
    o.z_damping_ns_per_m = a.z_damping.unwrap_or(o.z_damping_ns_per_m);
    o.rot_damping_nms_per_rad = a.rot_damping.unwrap_or(o.rot_damping_nms_per_rad);
    let errors = o.validate();
    if !errors.is_empty() {
        let lines: Vec<String> = errors.into_iter().map(|(f, why)| format!("{f} {why}")).collect();
        bail!("invalid ball: {}", lines.join("; "));
    }
    Ok(o)
}

fn tactile_from(s: &str) -> anyhow::Result<TactileMode> {
    TactileMode::parse(s).with_context(|| format!("unknown tactile mode {s:?} (none, 3d, normal, binary)"))
}

/// Both step-response tables: the profile's world, and the same world without joint friction.
fn print_step_response(profile: Profile, config: &SimConfig) {
    let frictionless = SimConfig { slide_frictionloss_n: 0.0, finger_frictionloss_nm: 0.0, ..config.clone() };
    for (label, c) in [("with the profile's joint friction", config), ("without joint friction", &frictionless)] {
        println!(
            "profile {}, {label} (slide {} N / {} N·s/m, fingers {} N·m, MCP {} / PIP {} N·m·s/rad); sub-step {} s",
            profile.as_str(),
            c.slide_frictionloss_n,
            c.slide_friction_damping_ns_per_m,
            c.finger_frictionloss_nm,
            c.mcp_friction_damping_nms_per_rad,
            c.pip_friction_damping_nms_per_rad,
            c.dt_s()
        );
        let seconds = 3.0;
        for r in sim::step_response(c, seconds) {
            let f = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.2} s"));
            println!(
                "  {:5}: from {:+.3} toward {:+.3}, reached {:+.3} after {seconds:.0} s; 63 % in {}, 95 % in {}",
                r.name,
                r.start,
                r.target,
                r.end,
                f(r.t63_s),
                f(r.t95_s)
            );
        }
    }
}

/// A trial's world, ball and tactile mode from `--trial-spec`.
fn trial_spec_from(path: &PathBuf) -> anyhow::Result<(SimConfig, ObjectSpec, TactileMode)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut value: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    if let Some(spec) = value.get_mut("spec") {
        value = spec.take();
    }
    let spec: experiment::TrialSpec = serde_json::from_value(value).with_context(|| format!("{} is not a trial spec", path.display()))?;
    let errors = spec.validate();
    if !errors.is_empty() {
        bail!("invalid trial spec in {}: {}", path.display(), errors.join("; "));
    }
    Ok((spec.sim_config(), spec.object.clone(), spec.tactile))
}

/// The trial a policy file names, if it names one.
fn policy_trial(policy: &ppo::Policy, path: &std::path::Path) -> anyhow::Result<Option<experiment::TrialSpec>> {
    let Some(json) = &policy.trial_spec else { return Ok(None) };
    let spec: experiment::TrialSpec =
        serde_json::from_str(json).with_context(|| format!("the trial named in {} is not a trial spec", path.display()))?;
    Ok(Some(spec))
}

/// The world, ball, tactile mode and episode length of the policy's own trial; every flag
/// given must agree with it (an error names both values).
fn from_policy_trial(args: &SimArgs, spec: &experiment::TrialSpec) -> anyhow::Result<(SimConfig, ObjectSpec, TactileMode)> {
    let config = spec.sim_config();
    let mut clashes = Vec::new();
    if let Some(p) = &args.profile {
        if *p != spec.profile {
            clashes.push(format!("--profile {} (the policy was trained in {})", p.as_str(), spec.profile.as_str()));
        }
    }
    if let Some(t) = &args.tactile {
        if t != spec.tactile.as_str() {
            clashes.push(format!("--tactile {t} (the policy was trained with {})", spec.tactile.as_str()));
        }
    }
    if let Some(o) = &args.object {
        if o != &spec.object.id {
            clashes.push(format!("--object {o} (the policy was trained with {})", spec.object.id));
        }
    }
    if [args.mass, args.radius, args.x_stiffness, args.x_damping, args.z_damping, args.rot_damping].iter().any(Option::is_some) {
        clashes.push(format!("a ball override (the policy was trained with ball {} as it was)", spec.object.id));
    }
    if let Some(sec) = args.seconds {
        let trained = spec.steps_per_episode as f64 * config.control_dt_s;
        if (sec - trained).abs() > 1e-9 {
            clashes.push(format!("--seconds {sec} (the policy's episodes last {trained} s: {} steps)", spec.steps_per_episode));
        }
    }
    if !args.world.is_empty() {
        let changed = experiment::params::apply_assignments(&config, &args.world, "world").map_err(anyhow::Error::msg)?;
        if changed != config {
            clashes.push(format!("--world {} (the policy was trained in its trial's world)", args.world.join(" --world ")));
        }
    }
    if !clashes.is_empty() {
        bail!("the policy names its trial, and these flags contradict it: {}; drop them, or pass --trial-spec to choose", clashes.join("; "));
    }
    Ok((config, spec.object.clone(), spec.tactile))
}

pub fn run(args: SimArgs) -> anyhow::Result<()> {
    let profile = args.profile.unwrap_or(Profile::Paper);
    let world = || -> anyhow::Result<SimConfig> {
        let c = experiment::params::apply_assignments(&profile.world(), &args.world, "world").map_err(anyhow::Error::msg)?;
        let errors = c.validate();
        if !errors.is_empty() {
            bail!("invalid world: {}", errors.iter().map(|(f, m)| format!("world.{f}: {m}")).collect::<Vec<_>>().join("; "));
        }
        Ok(c)
    };
    if args.step_response {
        print_step_response(profile, &world()?);
        return Ok(());
    }
    let policy = match (args.controller.as_str(), &args.policy) {
        ("policy", None) => bail!("policy controller needs --policy FILE"),
        ("policy", Some(path)) => {
            let policy = ppo::Policy::load(path).with_context(|| format!("loading policy {}", path.display()))?;
            let trial = policy_trial(&policy, path)?;
            Some((path, policy, trial))
        }
        _ => None,
    };
    let (config, object, tactile) = match (&args.trial_spec, policy.as_ref().and_then(|(_, _, t)| t.as_ref())) {
        (Some(path), _) => trial_spec_from(path)?,
        (None, Some(spec)) => from_policy_trial(&args, spec)?,
        (None, None) => {
            let seconds = args.seconds.unwrap_or(10.0);
            if !(seconds > 0.0 && seconds.is_finite()) {
                bail!("--seconds must be positive");
            }
            let mut config = world()?;
            config.steps_per_episode = (seconds / config.control_dt_s).round().max(1.0) as u32;
            (config, object_from(&args)?, tactile_from(args.tactile.as_deref().unwrap_or("3d"))?)
        }
    };
    let steps = config.steps_per_episode;
    let mut controller = match args.controller.as_str() {
        "idle" => Driver::Scripted(Controller::idle()),
        "random" => Driver::Scripted(Controller::random(args.seed)),
        "lift" => Driver::Scripted(Controller::lift(&config, &object)),
        "policy" => match policy {
            None => unreachable!("loaded above"),
            Some((path, policy, _)) => {
                if policy.obs_dim() != tactile.obs_dim() {
                    bail!(
                        "the policy in {} observes {} values but --tactile {} gives {}; pass the tactile mode it was trained with",
                        path.display(),
                        policy.obs_dim(),
                        tactile.as_str(),
                        tactile.obs_dim()
                    );
                }
                Driver::Policy(Box::new(policy))
            }
        },
        other => bail!("unknown controller {other:?} (idle, random, lift, policy)"),
    };

    let mut env = HandEnv::new(config, object.clone(), tactile);
    let mut obs = env.reset(args.seed);
    let ball = BallState {
        x_m: args.ball_x,
        z_m: args.ball_z.unwrap_or(object.radius_m),
        theta_rad: 0.0,
        vx_m_s: args.ball_vx,
        vz_m_s: args.ball_vz,
        wy_rad_s: args.ball_wy,
    };
    if ball != (BallState { z_m: object.radius_m, ..BallState::default() }) {
        env.set_ball_state(&ball);
    }

    let mut out: Box<dyn Write> = match &args.out {
        Some(path) => Box::new(std::io::BufWriter::new(std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?)),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    writeln!(out, "{},{}", TRACE_COLUMNS.join(","), CONTACT_COLUMNS.join(","))?;
    for step in 0..steps {
        obs = controller.step(&mut env, step, &obs).obs;
        let state = env.state().trace_values(args.c_r, args.c_l);
        let contacts = env.ball_contacts().trace_values();
        let row: Vec<String> = state.iter().chain(&contacts).map(|v| format!("{v}")).collect();
        writeln!(out, "{}", row.join(","))?;
    }
    out.flush()?;
    let s = env.episode_stats();
    eprintln!(
        "object={} controller={} tactile={} seed={} steps={} mean_lift_mm={:.2} max_lift_mm={:.2} lift_success_pct={:.1} rotations={:.3} contact_pct={:.1} grasp_pct={:.1}",
        object.id, args.controller, tactile.as_str(), args.seed, s.steps, s.mean_lift_mm, s.max_lift_mm, s.lift_success_pct, s.rotations, s.contact_pct, s.grasp_pct
    );
    Ok(())
}

/// What chooses the actions: a scripted controller (it commands in [−1, 1], encoded for the
/// world's action mapping), or a trained policy's mean action in the world's own action units
/// (deterministic replay).
enum Driver {
    Scripted(Controller),
    Policy(Box<ppo::Policy>),
}

impl Driver {
    fn step(&mut self, env: &mut HandEnv, step: u32, obs: &[f32]) -> sim::Step {
        match self {
            Driver::Scripted(c) => env.step_normalized(&c.act(step, obs)),
            Driver::Policy(p) => env.step(&p.act_mean(obs)),
        }
    }
}

pub fn bench(args: BenchSimArgs) -> anyhow::Result<()> {
    let object = ObjectSpec::preset(&args.object).with_context(|| format!("unknown object {:?} (O1–O4)", args.object))?;
    let mut config = experiment::params::apply_assignments(&args.profile.world(), &args.world, "world").map_err(anyhow::Error::msg)?;
    if let Some(n) = args.substeps {
        config.substeps = n;
    }
    let errors = config.validate();
    if !errors.is_empty() {
        bail!("invalid world: {errors:?}");
    }
    println!(
        "profile={} object={} joints={:?} control_dt_ms={} substep_ms={} substeps={} solver_iterations={} steps={} (one thread, random controller)",
        args.profile.as_str(),
        object.id,
        config.joints,
        config.control_dt_s * 1000.0,
        config.dt_s() * 1000.0,
        config.substeps,
        config.solver_iterations,
        args.steps
    );
    for name in args.tactile.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let tactile = tactile_from(name)?;
        let mut env = HandEnv::new(config.clone(), object.clone(), tactile);
        let mut controller = Controller::random(args.seed);
        let per_episode = config.steps_per_episode;
        let mut obs = env.reset(args.seed);
        let (wall_start, cpu_start) = (Instant::now(), thread_cpu_s());
        for i in 0..args.steps {
            let step = env.step_normalized(&controller.act(i % per_episode, &obs));
            obs = if step.done { env.reset(args.seed + 1 + (i / per_episode) as u64) } else { step.obs };
        }
        let wall = wall_start.elapsed().as_secs_f64();
        // On a shared machine wall time includes waiting for a core; the thread's own CPU time
        // is the figure per core.
        let cpu = match (cpu_start, thread_cpu_s()) {
            (Some(a), Some(b)) if b > a => b - a,
            _ => wall,
        };
        let substeps = args.steps as f64 * config.substeps as f64;
        println!(
            "tactile={} us_per_substep={:.2} us_per_control_step={:.1} control_steps_per_s={:.0} wall_control_steps_per_s={:.0}",
            tactile.as_str(),
            cpu * 1e6 / substeps,
            cpu * 1e6 / args.steps as f64,
            args.steps as f64 / cpu,
            args.steps as f64 / wall
        );
    }
    Ok(())
}

/// CPU time this thread has run (s), from Linux's schedstat; None elsewhere.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

//! `waddington demo`: the whole pipeline on one machine. It starts a coordinator on a fresh
//! SQLite file and a worker with one slot per core as real child processes talking HTTP over
//! loopback, submits the `quick` sweep, shows a progress bar until the sweep ends, then saves
//! the figures, the summary and the CSV export and says where they are.
//!
//! The children run in a process group of their own (the coordinator's), so a terminal's
//! Ctrl-C reaches the demo alone; on SIGINT or SIGTERM (a service manager's, `timeout`'s) the
//! demo stops the worker first, so it checkpoints and releases its leases while the coordinator
//! still answers, then the coordinator, and exits.

use std::fs;
use std::net::TcpListener;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};

#[derive(clap::Args)]
pub struct DemoArgs {
    /// Folder for the database, logs, figures and CSV (emptied of an earlier demo's database).
    #[arg(long, default_value = "demo-out")]
    pub out_dir: PathBuf,
    /// Loopback port of the coordinator (0: any free port).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Worker slots (parallel trials); default one per core.
    #[arg(long)]
    pub slots: Option<usize>,
    /// Sweep preset to submit.
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Submit this sweep definition (JSON file) instead of the preset.
    #[arg(long)]
    pub sweep: Option<PathBuf>,
    /// Keep the coordinator serving the dashboard after the sweep ends, until Ctrl-C or SIGTERM.
    #[arg(long)]
    pub keep_serving: bool,
}

/// The child processes, stopped when the demo ends, however it ends; `stop` is set by SIGINT
/// and SIGTERM.
struct Children {
    running: Vec<(&'static str, Child)>,
    stop: Arc<AtomicBool>,
}

impl Children {
    /// Listens for SIGINT and SIGTERM from now on.
    fn new() -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register(signal, stop.clone()).context("installing a signal handler")?;
        }
        Ok(Children { running: Vec::new(), stop })
    }

    /// Starts `command` as the demo's `name`, in the children's process group: the first child
    /// leads a new group, the others join it.
    fn spawn(&mut self, name: &'static str, command: &mut Command) -> anyhow::Result<()> {
        let group = self.running.first().map_or(0, |(_, leader)| leader.id() as i32);
        let child = command.process_group(group).spawn().with_context(|| format!("starting the {name}"))?;
        self.running.push((name, child));
        Ok(())
    }

    /// An error once a signal asked the demo to stop, or a child exited by itself.
    fn ensure_running(&mut self) -> anyhow::Result<()> {
        if self.stop_requested() {
            bail!("interrupted; stopping the worker and the coordinator");
        }
        for (name, child) in self.running.iter_mut() {
            if let Some(status) = child.try_wait()? {
                bail!("the {name} exited early ({status}); see its log");
            }
        }
        Ok(())
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        // The worker first: it checkpoints and releases its leases while the coordinator answers.
        for (_, child) in self.running.iter_mut().rev() {
            stop_gracefully(child);
        }
    }
}

/// SIGTERM (so a worker checkpoints and releases its leases), then SIGKILL after 10 s.
fn stop_gracefully(child: &mut Child) {
    // SAFETY: kill(2) with a pid we own; failure only means it has already exited.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    let _ = child.wait();
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    // Read the definition first, so a bad file fails before anything starts.
    let definition: Value = match &args.sweep {
        Some(path) => serde_json::from_str(&fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?)
            .with_context(|| format!("{} is not JSON", path.display()))?,
        None => json!({"preset": args.preset, "name": format!("demo ({})", args.preset)}),
    };
    let out = &args.out_dir;
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let db = out.join("waddington.db");
    for suffix in ["", "-wal", "-shm"] {
        let _ = fs::remove_file(format!("{}{suffix}", db.display()));
    }
    let port = match args.port {
        0 => free_port()?,
        // A busy default port should not stop the demo: take any free one and say so.
        p if TcpListener::bind(("127.0.0.1", p)).is_err() => {
            let free = free_port()?;
            eprintln!("port {p} is busy; using {free}");
            free
        }
        p => p,
    };
    let base = format!("http://127.0.0.1:{port}");
    let exe = std::env::current_exe()?;
    let slots = args.slots.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));

    // The demo's coordinator and worker are its own, on loopback: the tokens of a shell set up
    // for a real study (README, "Running a real study") must not lock the demo out of them.
    let private = |mut c: Command| {
        for var in ["WADDINGTON_ADMIN_TOKEN", "WADDINGTON_WORKER_TOKEN", "WADDINGTON_READ_TOKEN", "WADDINGTON_SERVER"] {
            c.env_remove(var);
        }
        c
    };
    let mut children = Children::new()?;
    children.spawn(
        "coordinator",
        private(Command::new(&exe))
            .args(["serve", "--db"])
            .arg(&db)
            .args(["--listen", &format!("127.0.0.1:{port}")])
            .stdout(Stdio::null())
            .stderr(log_file(out, "coordinator.log")?),
    )?;
    let http = agent();
    wait_healthy(&http, &base, &mut children)?;

    children.spawn(
        "worker",
        private(Command::new(&exe))
            .args(["work", "--server", &base, "--slots", &slots.to_string(), "--name", "demo"])
            .stdout(Stdio::null())
            .stderr(log_file(out, "worker.log")?),
    )?;

    let sweep = post_json(&http, &format!("{base}/api/sweeps"), &definition)?;
    let id = sweep["id"].as_str().map(str::to_string).unwrap_or_else(|| sweep["id"].to_string());
    println!("Dashboard: {base}/#/sweep/{id}");
    let slots_text = if slots == 1 { "1 worker slot".to_string() } else { format!("{slots} worker slots") };
    println!("Sweep {id}: {} trials, {slots_text}; logs in {}", sweep["trials"], out.display());

    let status = follow(&http, &base, &id, &mut children)?;
    let state = status["state"].as_str().unwrap_or("?").to_string();

    let saved = save_results(&http, &base, &id, out)?;
    println!("Sweep {id} ended: {state}");
    println!("Episodes CSV: {}", saved.csv.display());
    println!("Summary JSON: {}", saved.summary.display());
    for f in &saved.figures {
        println!("Figure: {}", f.display());
    }
    if args.keep_serving {
        println!("Serving the dashboard at {base}/ — Ctrl-C to stop.");
        // The coordinator keeps running (the worker has nothing left to do) until a signal;
        // then the children are stopped as `children` drops.
        while !children.stop_requested() {
            std::thread::sleep(Duration::from_millis(100));
        }
        println!("Stopping the worker and the coordinator.");
    }
    if state != "done" {
        bail!("the sweep ended {state}; see {}", out.join("worker.log").display());
    }
    Ok(())
}

fn free_port() -> anyhow::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

fn log_file(out: &Path, name: &str) -> anyhow::Result<fs::File> {
    Ok(fs::File::create(out.join(name))?)
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(60))).build().into()
}

fn wait_healthy(http: &ureq::Agent, base: &str, children: &mut Children) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        children.ensure_running()?;
        if let Ok(r) = http.get(&format!("{base}/healthz")).call() {
            if r.status().is_success() {
                return Ok(());
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    bail!("the coordinator did not answer {base}/healthz within 30 s")
}

fn post_json(http: &ureq::Agent, url: &str, body: &Value) -> anyhow::Result<Value> {
    let mut r = http.post(url).send_json(body)?;
    let status = r.status();
    let v: Value = r.body_mut().read_json().unwrap_or(Value::Null);
    if !status.is_success() {
        bail!("POST {url} answered {status}: {v}");
    }
    Ok(v)
}

fn get_json(http: &ureq::Agent, url: &str) -> anyhow::Result<Value> {
    let mut r = http.get(url).call()?;
    if !r.status().is_success() {
        bail!("GET {url} answered {}", r.status());
    }
    Ok(r.body_mut().read_json()?)
}

/// Polls the sweep until it is done, failed or cancelled, with a progress bar of episodes.
fn follow(http: &ureq::Agent, base: &str, id: &str, children: &mut Children) -> anyhow::Result<Value> {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40.cyan/blue}] {pos}/{len} episodes, ETA {eta} {msg}").unwrap().progress_chars("=> "),
    );
    // Without a terminal the bar is hidden, so print a line now and then instead.
    let plain = !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut last_line = Instant::now();
    loop {
        children.ensure_running()?;
        let s = get_json(http, &format!("{base}/api/sweeps/{id}"))?;
        if plain && last_line.elapsed() >= Duration::from_secs(10) {
            last_line = Instant::now();
            let t = &s["trials"];
            eprintln!(
                "{}/{} episodes; trials: {} done, {} running, {} queued, {} failed; ETA {:.0} s",
                s["episodes_done"],
                s["episodes_total"],
                t["done"],
                t["running"],
                t["queued"],
                t["failed"],
                s["eta_s"].as_f64().unwrap_or(f64::NAN)
            );
        }
        bar.set_length(s["episodes_total"].as_u64().unwrap_or(1).max(1));
        bar.set_position(s["episodes_done"].as_u64().unwrap_or(0));
        let t = &s["trials"];
        bar.set_message(format!("| trials: {} done, {} running, {} queued, {} failed", t["done"], t["running"], t["queued"], t["failed"]));
        match s["state"].as_str() {
            Some("done" | "failed" | "cancelled") => {
                bar.finish();
                return Ok(s);
            }
            _ => std::thread::sleep(Duration::from_millis(500)),
        }
    }
}

struct Saved {
    csv: PathBuf,
    summary: PathBuf,
    figures: Vec<PathBuf>,
}

fn download(http: &ureq::Agent, url: &str, to: &Path) -> anyhow::Result<bool> {
    let mut r = http.get(url).call()?;
    if !r.status().is_success() {
        return Ok(false);
    }
    let bytes = r.body_mut().with_config().limit(1 << 30).read_to_vec()?;
    fs::write(to, bytes)?;
    Ok(true)
}

fn save_results(http: &ureq::Agent, base: &str, id: &str, out: &Path) -> anyhow::Result<Saved> {
    let csv = out.join("episodes.csv");
    download(http, &format!("{base}/api/sweeps/{id}/episodes.csv"), &csv)?;
    let summary = out.join("summary.json");
    download(http, &format!("{base}/api/sweeps/{id}/summary"), &summary)?;
    let dir = out.join("figures");
    fs::create_dir_all(&dir)?;
    let mut figures = Vec::new();
    for figure in figures::Figure::ALL {
        let path = dir.join(format!("{}.svg", figure.name()));
        if download(http, &format!("{base}/api/sweeps/{id}/figures/{}.svg", figure.name()), &path)? {
            figures.push(path);
        }
    }
    Ok(Saved { csv, summary, figures })
}

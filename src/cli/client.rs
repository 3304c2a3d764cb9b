//! `waddington sweep …`, `waddington workers` and `waddington backup`: a command-line client of
//! a coordinator over HTTP, for what the dashboard does — submit, validate, watch, cancel,
//! resume, extend, delete and download sweeps, and list the workers — and for copying its
//! database while it serves. Output is for people; `--json` prints the coordinator's answer as
//! it came.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use serde_json::Value;

/// Where the coordinator is and the tokens to present.
#[derive(Args, Clone)]
pub struct ServerArgs {
    /// The coordinator's URL.
    #[arg(long, env = "WADDINGTON_SERVER", hide_env_values = true, default_value = "http://127.0.0.1:8080")]
    pub server: String,
    /// Admin token: needed to submit, validate, label, cancel, resume, extend, delete and back
    /// up when the coordinator sets one; it also reads.
    #[arg(long, env = "WADDINGTON_ADMIN_TOKEN", hide_env_values = true)]
    pub admin_token: Option<String>,
    /// Read token, when the coordinator sets one (`WADDINGTON_READ_TOKEN`).
    #[arg(long, env = "WADDINGTON_READ_TOKEN", hide_env_values = true)]
    pub read_token: Option<String>,
    /// Print the coordinator's JSON answer instead of a summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Create a sweep from a JSON definition (a file, or `-` for stdin); prints its id.
    Submit {
        file: PathBuf,
        /// Then watch it to its end (as `sweep watch`).
        #[arg(long)]
        watch: bool,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Check a definition and print its trials, samples and estimated core-hours; stores nothing.
    Validate {
        file: PathBuf,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Every sweep, one line each, newest first.
    List {
        /// Only sweeps in this state (queued, running, done, failed, cancelled).
        #[arg(long)]
        state: Option<String>,
        /// Only sweeps with this tag.
        #[arg(long)]
        tag: Option<String>,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Set a sweep's tags (`--tag`, repeatable; they replace the old ones; `--no-tags` clears
    /// them) and/or its note (`--note`); what is not given stays as it is.
    Label {
        id: i64,
        /// A tag (1 to 32 letters, digits or -_.:/); repeat it for several.
        #[arg(long, conflicts_with = "no_tags")]
        tag: Vec<String>,
        /// Remove every tag.
        #[arg(long)]
        no_tags: bool,
        /// The sweep's note (an empty string clears it).
        #[arg(long)]
        note: Option<String>,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// One sweep's state, trials and episodes.
    Status {
        id: i64,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Follow a sweep with a progress bar; exits 0 when it is done, 1 when it failed or was
    /// cancelled.
    Watch {
        id: i64,
        /// Seconds between polls.
        #[arg(long, default_value_t = 2.0)]
        interval_s: f64,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Cancel a sweep: its queued and running trials stop.
    Cancel {
        id: i64,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Requeue a sweep's cancelled and failed trials.
    Resume {
        id: i64,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Add seeds to a sweep: a count after its largest (`--more N`) or a list (`--seed S`,
    /// repeatable).
    Extend {
        id: i64,
        /// This many new seeds, numbered after the sweep's largest.
        #[arg(long, conflicts_with = "seed")]
        more: Option<u64>,
        /// A seed to add (not already in the sweep); repeat it for several.
        #[arg(long)]
        seed: Vec<u64>,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Delete a finished sweep with everything stored for it.
    Delete {
        id: i64,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Write a sweep's episodes.csv, summary.json, trials.json, status.json and its figures
    /// (SVG) into a directory; a sweep of several variants gets a folder of figures per variant.
    /// Each file is written through NAME.partial and renamed once whole: an answer cut off
    /// (the coordinator stopped, the sweep deleted meanwhile) fails the command and leaves no
    /// partial file.
    Download {
        id: i64,
        /// The directory to write into (created if missing; files in it are replaced once the
        /// new one is whole).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Write one sweep, whole, into one file (its definition, trials, every episode row,
    /// replays, policies and each unfinished trial's checkpoint; gzip), for `sweep import` on
    /// another coordinator.
    Export {
        id: i64,
        /// The file to write (through `FILE.partial`, renamed once whole and checked).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        server: ServerArgs,
    },
    /// Store a file `sweep export` wrote as a new sweep on this coordinator (new ids; trials
    /// that were running resume from their checkpoints). A bad file stores nothing.
    Import {
        file: PathBuf,
        #[command(flatten)]
        server: ServerArgs,
    },
}

/// `waddington backup`: a consistent copy of a running coordinator's database.
#[derive(Args)]
pub struct BackupArgs {
    /// The file to write (through `FILE.partial`, renamed once whole; an existing FILE is
    /// replaced only then).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub server: ServerArgs,
}

/// The first 16 bytes of every SQLite database file.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// The coordinator, as this client calls it.
struct Coordinator {
    agent: ureq::Agent,
    args: ServerArgs,
}

impl Coordinator {
    fn new(args: &ServerArgs) -> Self {
        let agent = ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(600))).build().into();
        Coordinator { agent, args: ServerArgs { server: args.server.trim_end_matches('/').to_string(), ..args.clone() } }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.args.server)
    }

    fn bearer(&self) -> Option<String> {
        self.args.admin_token.as_ref().or(self.args.read_token.as_ref()).map(|t| format!("Bearer {t}"))
    }

    /// The JSON answer of a call, or an error naming the coordinator's reason.
    fn call(&self, method: &str, path: &str, body: Option<&[u8]>) -> Result<Value> {
        self.answer(method, path, self.send(method, &self.url(path), body, &[]))
    }

    /// A GET with query parameters (encoded), answered as `call`.
    fn get_query(&self, path: &str, query: &[(&str, String)]) -> Result<Value> {
        self.answer("GET", path, self.send("GET", &self.url(path), None, query))
    }

    fn send(&self, method: &str, url: &str, body: Option<&[u8]>, query: &[(&str, String)]) -> Result<ureq::http::Response<ureq::Body>, ureq::Error> {
        let auth = self.bearer();
        let body = body.unwrap_or(b"{}");
        match method {
            "GET" => with_auth(self.agent.get(url), auth).query_pairs(query.iter().map(|(k, v)| (*k, v.as_str()))).call(),
            "DELETE" => with_auth(self.agent.delete(url), auth).header("X-Requested-With", "waddington-cli").call(),
            "PATCH" => with_auth(self.agent.patch(url), auth)
                .header("X-Requested-With", "waddington-cli")
                .header("Content-Type", "application/json")
                .send(body),
            _ => with_auth(self.agent.post(url), auth).header("Content-Type", "application/json").send(body),
        }
    }

    /// The JSON answer, or an error naming the coordinator's reason.
    fn answer(&self, method: &str, path: &str, result: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Result<Value> {
        let mut resp = result.with_context(|| format!("cannot reach the coordinator at {}", self.args.server))?;
        let status = resp.status().as_u16();
        let text = resp.body_mut().read_to_string().unwrap_or_default();
        let value: Value = serde_json::from_str(&text).unwrap_or(Value::String(text));
        if (200..300).contains(&status) {
            return Ok(value);
        }
        bail!("{method} {path}: {status} {}", explain(status, &value))
    }

    /// Streams a GET's body into `file` (through [`write_whole`]: a body cut off is an error
    /// and leaves no file); false when the coordinator has nothing there (404, or a sweep with
    /// no rows yet).
    fn download(&self, path: &str, query: &[(&str, &str)], file: &Path) -> Result<bool> {
        let mut resp = with_auth(self.agent.get(&self.url(path)), self.bearer())
            .query_pairs(query.iter().copied())
            .call()
            .with_context(|| format!("GET {path}"))?;
        let status = resp.status().as_u16();
        // 409: a sweep with no rows yet has no figure to draw.
        if status == 404 || status == 409 || status == 422 {
            return Ok(false);
        }
        if !(200..300).contains(&status) {
            let text = resp.body_mut().read_to_string().unwrap_or_default();
            bail!("GET {path}: {status} {}", explain(status, &serde_json::from_str(&text).unwrap_or(Value::String(text))));
        }
        write_whole(file, |out| {
            std::io::copy(&mut resp.body_mut().with_config().limit(u64::MAX).reader(), out)
                .with_context(|| format!("GET {path}: the answer was cut off while writing {}", file.display()))?;
            Ok(())
        })?;
        Ok(true)
    }
}

/// Writes `file` through `FILE.partial`, renamed to FILE only once `write` succeeded: on any
/// error nothing is left at either name but what FILE was before.
fn write_whole<T>(file: &Path, write: impl FnOnce(&mut std::fs::File) -> Result<T>) -> Result<T> {
    let mut partial = file.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    let opened = std::fs::OpenOptions::new().read(true).write(true).create(true).truncate(true).open(&partial);
    let written = opened.with_context(|| format!("create {}", partial.display())).and_then(|mut out| write(&mut out));
    let renamed = written.and_then(|value| {
        std::fs::rename(&partial, file).with_context(|| format!("rename {} to {}", partial.display(), file.display()))?;
        Ok(value)
    });
    if renamed.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    renamed
}

fn with_auth<B>(r: ureq::RequestBuilder<B>, auth: Option<String>) -> ureq::RequestBuilder<B> {
    match auth {
        Some(a) => r.header("Authorization", &a),
        None => r,
    }
}

/// The coordinator's error body in words: its message and every field it names.
fn explain(status: u16, v: &Value) -> String {
    let mut out = v["message"].as_str().map(str::to_string).unwrap_or_else(|| v.to_string());
    if let Some(fields) = v["fields"].as_array() {
        for f in fields {
            out.push_str(&format!("\n  {}: {}", f["field"].as_str().unwrap_or("?"), f["message"].as_str().unwrap_or("?")));
        }
    }
    if status == 401 {
        out.push_str(" (give --admin-token or set WADDINGTON_ADMIN_TOKEN; for reads a --read-token / WADDINGTON_READ_TOKEN is enough)");
    }
    out
}

fn read_definition(file: &Path) -> Result<Vec<u8>> {
    if file == Path::new("-") {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut buf).context("read the definition from stdin")?;
        return Ok(buf);
    }
    std::fs::read(file).with_context(|| format!("read {}", file.display()))
}

fn print_json(v: &Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// One line of a sweep's status.
fn status_line(s: &Value) -> String {
    let t = &s["trials"];
    let total = s["episodes_total"].as_f64().unwrap_or(0.0);
    let done = s["episodes_done"].as_f64().unwrap_or(0.0);
    format!(
        "sweep {} {:?}: {}; trials {} done, {} running, {} queued, {} failed, {} cancelled of {}; episodes {} of {} ({:.1} %){}",
        s["id"],
        s["name"].as_str().unwrap_or(""),
        s["state"].as_str().unwrap_or("?"),
        t["done"],
        t["running"],
        t["queued"],
        t["failed"],
        t["cancelled"],
        t["total"],
        done,
        total,
        if total > 0.0 { 100.0 * done / total } else { 0.0 },
        s["eta_s"].as_f64().filter(|e| *e > 0.0).map(|e| format!(", ETA {:.0} s", e)).unwrap_or_default(),
    ) + &waiting_text(s)
        + &tags_text(s)
}

/// "; no worker connected: …" while an open sweep has no worker to run it.
fn waiting_text(s: &Value) -> String {
    let open = matches!(s["state"].as_str(), Some("queued" | "running"));
    if open && s["workers_connected"].as_i64() == Some(0) {
        "; no worker connected: the sweep waits for one (`waddington work --server URL`)".to_string()
    } else {
        String::new()
    }
}

/// "; tags a, b" when the sweep has tags.
fn tags_text(s: &Value) -> String {
    let tags: Vec<&str> = s["tags"].as_array().into_iter().flatten().filter_map(Value::as_str).collect();
    if tags.is_empty() {
        String::new()
    } else {
        format!("; tags {}", tags.join(", "))
    }
}

pub fn run(cmd: SweepCommand) -> Result<()> {
    match cmd {
        SweepCommand::Submit { file, watch, server } => {
            let c = Coordinator::new(&server);
            let v = c.call("POST", "/api/sweeps", Some(&read_definition(&file)?))?;
            let id = v["id"].as_i64().context("the coordinator's answer has no sweep id")?;
            if server.json {
                print_json(&v)?;
            } else {
                eprintln!(
                    "sweep {id} {:?} created: {} trials, {} episodes ({} simulated)",
                    v["name"].as_str().unwrap_or(""),
                    v["trials"],
                    v["episodes_total"],
                    v["episodes_simulated"]
                );
                println!("{id}");
            }
            if watch {
                return watch_sweep(&c, id, 2.0);
            }
        }
        SweepCommand::Validate { file, server } => {
            let c = Coordinator::new(&server);
            let v = c.call("POST", "/api/sweeps/validate", Some(&read_definition(&file)?))?;
            if server.json {
                print_json(&v)?;
            } else {
                println!(
                    "valid: {} trials, {} episodes ({} simulated), {} samples simulated, ≈ {:.2} core-hours at {} samples/s per core",
                    v["trials"],
                    v["episodes_total"],
                    v["episodes_simulated"],
                    v["samples_simulated"],
                    v["core_hours"].as_f64().unwrap_or(0.0),
                    v["samples_per_core_s"]
                );
                if let Some(d) = v["design"].as_object() {
                    let looks: Vec<String> = d["looks"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .map(|l| {
                            format!(
                                "{} seeds: z {:.3} (p {:.4})",
                                l["seeds_per_cell"],
                                l["boundary_z"].as_f64().unwrap_or(f64::NAN),
                                l["boundary_p"].as_f64().unwrap_or(f64::NAN)
                            )
                        })
                        .collect();
                    println!(
                        "design: {} hypotheses, two-sided α {} ({} correction, {} spending), futility below {}; looks {}; at most {} trials",
                        d["hypotheses"],
                        d["alpha"],
                        d["correction"].as_str().unwrap_or("?"),
                        d["spending"].as_str().unwrap_or("?"),
                        d["futility_below"],
                        looks.join(", "),
                        d["trials_at_most"]
                    );
                }
            }
        }
        SweepCommand::List { state, tag, server } => {
            let query: Vec<(&str, String)> = [("state", state), ("tag", tag)].into_iter().filter_map(|(k, v)| v.map(|v| (k, v))).collect();
            let v = Coordinator::new(&server).get_query("/api/sweeps", &query)?;
            if server.json {
                return print_json(&v);
            }
            for s in v["sweeps"].as_array().into_iter().flatten() {
                println!("{}", status_line(s));
            }
        }
        SweepCommand::Status { id, server } => {
            let v = Coordinator::new(&server).call("GET", &format!("/api/sweeps/{id}"), None)?;
            if server.json {
                return print_json(&v);
            }
            println!("{}", status_line(&v));
            if let Some(note) = v["note"].as_str().filter(|n| !n.is_empty()) {
                println!("note: {note}");
            }
        }
        SweepCommand::Watch { id, interval_s, server } => return watch_sweep(&Coordinator::new(&server), id, interval_s),
        SweepCommand::Cancel { id, server } => lifecycle(&server, "POST", &format!("/api/sweeps/{id}/cancel"), status_line)?,
        SweepCommand::Resume { id, server } => lifecycle(&server, "POST", &format!("/api/sweeps/{id}/resume"), |v| {
            format!("requeued {} trials; {}", v["requeued"], status_line(&v["sweep"]))
        })?,
        SweepCommand::Extend { id, more, seed, server } => {
            let body = match more {
                Some(n) => serde_json::json!({ "seeds": n }),
                None if !seed.is_empty() => serde_json::json!({ "seeds": seed }),
                None => bail!("give --more N or --seed S (repeatable)"),
            };
            let v = Coordinator::new(&server).call("POST", &format!("/api/sweeps/{id}/seeds"), Some(body.to_string().as_bytes()))?;
            if server.json {
                return print_json(&v);
            }
            println!("added {} trials for seeds {}; {}", v["added"], v["seeds"], status_line(&v["sweep"]));
        }
        SweepCommand::Label { id, tag, no_tags, note, server } => {
            let mut body = serde_json::Map::new();
            if no_tags || !tag.is_empty() {
                body.insert("tags".into(), serde_json::json!(tag));
            }
            if let Some(note) = note {
                body.insert("note".into(), Value::String(note));
            }
            if body.is_empty() {
                bail!("give --tag T (repeatable), --no-tags or --note TEXT");
            }
            let v = Coordinator::new(&server).call("PATCH", &format!("/api/sweeps/{id}"), Some(Value::Object(body).to_string().as_bytes()))?;
            if server.json {
                return print_json(&v);
            }
            println!("{}", status_line(&v));
        }
        SweepCommand::Delete { id, server } => lifecycle(&server, "DELETE", &format!("/api/sweeps/{id}"), |v| {
            format!("deleted sweep {}: {} trials, {} episode rows", v["deleted"], v["trials"], v["episodes"])
        })?,
        SweepCommand::Download { id, out, server } => download(&Coordinator::new(&server), id, &out)?,
        SweepCommand::Export { id, out, server } => export(&Coordinator::new(&server), id, &out)?,
        SweepCommand::Import { file, server } => import(&Coordinator::new(&server), &file)?,
    }
    Ok(())
}

fn lifecycle(server: &ServerArgs, method: &str, path: &str, say: impl Fn(&Value) -> String) -> Result<()> {
    let v = Coordinator::new(server).call(method, path, Some(b"{}"))?;
    if server.json {
        return print_json(&v);
    }
    println!("{}", say(&v));
    Ok(())
}

/// Polls the sweep with a progress bar of its episodes until it ends.
fn watch_sweep(c: &Coordinator, id: i64, interval_s: f64) -> Result<()> {
    use indicatif::{ProgressBar, ProgressStyle};
    let bar = ProgressBar::new(0);
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} episodes {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    let interval = Duration::from_secs_f64(interval_s.clamp(0.1, 3600.0));
    let mut misses = 0;
    let mut said_waiting = false;
    loop {
        let s = match c.call("GET", &format!("/api/sweeps/{id}"), None) {
            Ok(s) => {
                misses = 0;
                s
            }
            // A coordinator restarting is not the end of the sweep: keep trying for a while.
            Err(e) if misses < 30 && format!("{e:#}").contains("cannot reach") => {
                misses += 1;
                bar.set_message(format!("(coordinator unreachable, retrying: {e:#})"));
                std::thread::sleep(interval);
                continue;
            }
            Err(e) => return Err(e),
        };
        // Said once, on stdout, so that a watch without a terminal is not silent.
        let waiting = waiting_text(&s);
        if !waiting.is_empty() && !said_waiting {
            bar.suspend(|| println!("sweep {id}{waiting}"));
            said_waiting = true;
        }
        said_waiting &= !waiting.is_empty();
        bar.set_length(s["episodes_total"].as_u64().unwrap_or(0));
        bar.set_position(s["episodes_done"].as_u64().unwrap_or(0));
        let t = &s["trials"];
        bar.set_message(format!(
            "{}; trials {} done, {} running, {} queued, {} failed",
            s["state"].as_str().unwrap_or("?"),
            t["done"],
            t["running"],
            t["queued"],
            t["failed"]
        ));
        match s["state"].as_str() {
            Some("done") => {
                bar.finish();
                println!("{}", status_line(&s));
                return Ok(());
            }
            Some(end @ ("failed" | "cancelled")) => {
                bar.abandon();
                println!("{}", status_line(&s));
                bail!("sweep {id} ended {end}");
            }
            _ => std::thread::sleep(interval),
        }
    }
}

fn download(c: &Coordinator, id: i64, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    let status = c.call("GET", &format!("/api/sweeps/{id}"), None)?;
    let trials = c.call("GET", &format!("/api/sweeps/{id}/trials"), None)?;
    for (name, value) in [("status.json", &status), ("trials.json", &trials)] {
        let text = serde_json::to_string_pretty(value)?;
        write_whole(&out.join(name), |f| f.write_all(text.as_bytes()).with_context(|| format!("write {name}")))?;
    }
    let mut written = vec!["status.json".to_string(), "trials.json".to_string()];
    let mut skipped = Vec::new();
    let mut files: Vec<(PathBuf, String, Option<&str>)> = vec![
        ("episodes.csv".into(), format!("/api/sweeps/{id}/episodes.csv"), None),
        ("summary.json".into(), format!("/api/sweeps/{id}/summary"), None),
    ];
    // A sweep with registered hypotheses: what the coordinator has decided of them.
    if status["definition"]["hypotheses"].as_array().is_some_and(|h| !h.is_empty()) {
        files.push(("claims.json".into(), format!("/api/sweeps/{id}/claims"), None));
        files.push(("claims.md".into(), format!("/api/sweeps/{id}/claims.md"), None));
    }
    // A figure draws one variant; with several, each gets its own folder of figures.
    let variants: Vec<&str> = status["definition"]["variants"].as_array().into_iter().flatten().filter_map(|v| v["name"].as_str()).collect();
    for f in figures::Figure::ALL {
        let figure = format!("/api/sweeps/{id}/figures/{}.svg", f.name());
        if variants.len() > 1 {
            for (v, folder) in variants.iter().zip(folder_names(&variants)) {
                files.push((Path::new(&folder).join(format!("{}.svg", f.name())), figure.clone(), Some(v)));
            }
        } else {
            files.push((format!("{}.svg", f.name()).into(), figure, None));
        }
    }
    for (name, path, variant) in files {
        let file = out.join(&name);
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
        }
        let shown = name.display().to_string();
        let query: Vec<(&str, &str)> = variant.map(|v| ("variant", v)).into_iter().collect();
        if c.download(&path, &query, &file)? {
            written.push(shown);
        } else {
            skipped.push(shown);
        }
    }
    let mut stdout = std::io::stdout();
    writeln!(stdout, "wrote {} files to {}: {}", written.len(), out.display(), written.join(", "))?;
    if !skipped.is_empty() {
        writeln!(stdout, "not yet there (no rows to draw or count): {}", skipped.join(", "))?;
    }
    Ok(())
}

/// Each variant's folder: its name as a folder name ([`file_name_for`]), and where two variants'
/// names would give the same folder (`link 0.05` and `link_0.05`; or the same but for case, on a
/// file system that ignores case) each of them gets `~N` after it, N its position among the
/// sweep's variants, so no variant's figures overwrite another's.
fn folder_names(variants: &[&str]) -> Vec<String> {
    let plain: Vec<String> = variants.iter().map(|v| file_name_for(v)).collect();
    let shared = |name: &String| plain.iter().filter(|o| o.eq_ignore_ascii_case(name)).count() > 1;
    plain.iter().enumerate().map(|(i, name)| if shared(name) { format!("{name}~{}", i + 1) } else { name.clone() }).collect()
}

/// A variant's name as a folder name: letters, digits, `-`, `_` and `.` kept, anything else `_`.
fn file_name_for(variant: &str) -> String {
    let name: String = variant.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    if name.chars().all(|c| c == '.') {
        format!("variant-{name}")
    } else {
        name
    }
}

/// `waddington backup`: `POST /api/backup` into `FILE.partial`, checked (an SQLite file, every
/// byte the coordinator announced), synced and renamed to FILE ([`write_whole`]). On any error
/// nothing is left at either name but what FILE was before.
pub fn backup(args: BackupArgs) -> Result<()> {
    let c = Coordinator::new(&args.server);
    let bytes = write_whole(&args.out, |out| fetch_backup(&c, out)).with_context(|| format!("back up into {}", args.out.display()))?;
    if args.server.json {
        return print_json(&serde_json::json!({ "out": args.out, "bytes": bytes }));
    }
    println!("wrote {}: {bytes} bytes ({:.1} MB), a copy of the coordinator's database", args.out.display(), bytes as f64 / 1e6);
    Ok(())
}

/// The backup's bytes into `out`; their count.
fn fetch_backup(c: &Coordinator, out: &mut std::fs::File) -> Result<u64> {
    let path = "/api/backup";
    let mut resp = c.send("POST", &c.url(path), None, &[]).with_context(|| format!("cannot reach the coordinator at {}", c.args.server))?;
    let status = resp.status().as_u16();
    if !(200..300).contains(&status) {
        let text = resp.body_mut().read_to_string().unwrap_or_default();
        bail!("POST {path}: {status} {}", explain(status, &serde_json::from_str(&text).unwrap_or(Value::String(text))));
    }
    let announced = resp.headers().get("content-length").and_then(|v| v.to_str().ok()).and_then(|v| v.parse::<u64>().ok());
    let bytes = std::io::copy(&mut resp.body_mut().with_config().limit(u64::MAX).reader(), out)
        .with_context(|| format!("POST {path}: the copy was cut off while writing it"))?;
    out.sync_all().context("sync the copy")?;
    if let Some(n) = announced.filter(|n| *n != bytes) {
        bail!("POST {path}: the coordinator announced {n} bytes and sent {bytes}");
    }
    let mut head = Vec::with_capacity(SQLITE_MAGIC.len());
    std::io::Seek::rewind(out)?;
    std::io::Read::read_to_end(&mut std::io::Read::take(&mut *out, SQLITE_MAGIC.len() as u64), &mut head)?;
    if head != SQLITE_MAGIC {
        bail!("POST {path}: the answer is not an SQLite database (it begins {:?})", String::from_utf8_lossy(&head));
    }
    Ok(bytes)
}

/// `waddington workers`: the workers the coordinator has heard from.
pub fn workers(server: ServerArgs) -> Result<()> {
    let v = Coordinator::new(&server).call("GET", "/api/workers", None)?;
    if server.json {
        return print_json(&v);
    }
    println!("{} connected (heard from within {} s)", v["connected"], v["window_s"]);
    for w in v["workers"].as_array().into_iter().flatten() {
        let trials: Vec<String> =
            w["trials"].as_array().into_iter().flatten().map(|t| format!("trial {} (sweep {})", t["trial_id"], t["sweep_id"])).collect();
        println!(
            "{} {}: slot ids {}, protocol {}, build {}, last contact {:.0} s ago{}",
            w["name"].as_str().unwrap_or("?"),
            w["state"].as_str().unwrap_or("?"),
            w["slots"].as_array().map_or("?".to_string(), |s| s.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ")),
            w["protocol"],
            w["build"].as_str().unwrap_or("?"),
            w["last_contact_s_ago"].as_f64().unwrap_or(f64::NAN),
            if trials.is_empty() { String::new() } else { format!("; holds {}", trials.join(", ")) }
        );
    }
    Ok(())
}

/// `waddington sweep export`: `GET /api/sweeps/{id}/archive` into `out` through [`write_whole`],
/// checked (as many bytes as announced, gzip).
fn export(c: &Coordinator, id: i64, out: &Path) -> Result<()> {
    let path = format!("/api/sweeps/{id}/archive");
    let (bytes, sha256) = write_whole(out, |file| {
        let mut resp =
            with_auth(c.agent.get(&c.url(&path)), c.bearer()).call().with_context(|| format!("cannot reach the coordinator at {}", c.args.server))?;
        let status = resp.status().as_u16();
        if !(200..300).contains(&status) {
            let text = resp.body_mut().read_to_string().unwrap_or_default();
            bail!("GET {path}: {status} {}", explain(status, &serde_json::from_str(&text).unwrap_or(Value::String(text))));
        }
        let header = |name: &str| resp.headers().get(name).and_then(|v| v.to_str().ok()).map(str::to_string);
        let announced = header("content-length").and_then(|v| v.parse::<u64>().ok());
        let sha256 = header("x-waddington-archive-sha256").unwrap_or_default();
        let bytes = std::io::copy(&mut resp.body_mut().with_config().limit(u64::MAX).reader(), file)
            .with_context(|| format!("GET {path}: the archive was cut off while writing {}", out.display()))?;
        file.sync_all().with_context(|| format!("sync {}", out.display()))?;
        if let Some(n) = announced.filter(|n| *n != bytes) {
            bail!("GET {path}: the coordinator announced {n} bytes and sent {bytes}");
        }
        let mut head = [0u8; 2];
        std::io::Seek::rewind(file)?;
        std::io::Read::read_exact(file, &mut head).context("the archive is empty")?;
        if head != [0x1f, 0x8b] {
            bail!("GET {path}: the answer is not gzip");
        }
        Ok((bytes, sha256))
    })?;
    if c.args.json {
        return print_json(&serde_json::json!({ "out": out, "bytes": bytes, "sha256": sha256 }));
    }
    println!("wrote {}: sweep {id}, {bytes} bytes ({:.1} MB), content SHA-256 {sha256}", out.display(), bytes as f64 / 1e6);
    Ok(())
}

/// `waddington sweep import`: the file as `POST /api/sweeps/import`'s body.
fn import(c: &Coordinator, file: &Path) -> Result<()> {
    let path = "/api/sweeps/import";
    // Streamed from the file, never held whole: an archive may be gigabytes.
    let mut body = std::fs::File::open(file).with_context(|| format!("read {}", file.display()))?;
    let resp = with_auth(c.agent.post(&c.url(path)), c.bearer())
        .header("Content-Type", "application/gzip")
        .header("X-Requested-With", "waddington-cli")
        .send(ureq::SendBody::from_reader(&mut body));
    let v = c.answer("POST", path, resp)?;
    if c.args.json {
        return print_json(&v);
    }
    println!(
        "imported {} as sweep {} ({:?}): {} trials, {} episode rows; {} to run ({} resume from their checkpoints)",
        file.display(),
        v["id"],
        v["name"].as_str().unwrap_or_default(),
        v["rows"]["trials"],
        v["rows"]["episodes"].as_u64().unwrap_or(0),
        v["unfinished"],
        v["requeued"],
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_whose_names_give_the_same_folder_get_folders_of_their_own() {
        assert_eq!(folder_names(&["link 0.05", "link_0.05", "base"]), ["link_0.05~1", "link_0.05~2", "base"]);
        assert_eq!(folder_names(&["Fast", "fast", "slow"]), ["Fast~1", "fast~2", "slow"]);
        assert_eq!(folder_names(&["a", "b"]), ["a", "b"]);
        assert_eq!(folder_names(&["..", "x"]), ["variant-..", "x"]);
    }
}

//! Reads that cannot lie, against a real `waddington serve` and real sockets: a CSV download
//! carries every row of the trials as listed when it began, or its body is cut off (no last
//! chunk) — never a clean short file — when the sweep is deleted while it streams; rows stored
//! meanwhile are left out of every trial alike; `sweep download` fails and keeps no partial
//! file when the coordinator dies mid-body; and with `Accept-Encoding: gzip` the CSV comes
//! compressed and decodes to the same bytes.
//!
//! The downloads here read through a client socket with a small receive buffer, so the
//! coordinator cannot have sent the whole export into the kernel before the test acts.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::os::fd::AsRawFd;
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::common::{free_port, http, parse_csv, temp_dir, Coordinator, BIN};

/// A sweep of `trials` trials (seeds of one cell) of `episodes` episodes.
fn sweep(name: &str, trials: u32, episodes: u32) -> Value {
    json!({"name": name, "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": trials, "episodes": episodes, "steps_per_episode": 10})
}

/// Episodes `from..=to` as an ingestion body, each row's values its own.
fn rows(from: u32, to: u32) -> String {
    let rows: Vec<String> = (from..=to)
        .map(|e| {
            let x = e as f64;
            format!(
                r#"{{"episode":{e},"c_r":0.5,"c_l":0.5,"lr_mult":0.9,"cumulative_reward":{r},"reward_rot":1.5,"reward_lift":{l},"mean_lift_mm":{m},"max_lift_mm":{mx},"lift_success_pct":12.5,"rotations":0.25,"contact_pct":40.0,"policy_loss":-0.0125,"value_loss":2.5,"entropy":9.875,"approx_kl":0.001,"clip_frac":0.03}}"#,
                r = -1998.5 + x / 8.0,
                l = -2000.0 + x / 8.0,
                m = x / 16.0,
                mx = x / 16.0 + 6.0
            )
        })
        .collect();
    format!(r#"{{"episodes":[{}]}}"#, rows.join(","))
}

/// A lease the test holds as a worker would: (lease id, token, trial id).
struct Lease {
    id: i64,
    token: String,
    trial: i64,
}

fn claim(c: &Coordinator, slot: u32) -> Option<Lease> {
    let mut r = http()
        .post(format!("{}/api/leases", c.base))
        .header(experiment::protocol::PROTOCOL_HEADER, experiment::protocol::PROTOCOL_VERSION.to_string())
        .send_json(json!({"worker": "csv-test", "slot": slot}))
        .unwrap();
    match r.status().as_u16() {
        204 => None,
        201 => {
            let v: Value = r.body_mut().read_json().unwrap();
            Some(Lease {
                id: v["lease"]["id"].as_i64().unwrap(),
                token: v["lease"]["token"].as_str().unwrap().into(),
                trial: v["trial"]["id"].as_i64().unwrap(),
            })
        }
        s => panic!("claim answered {s}: {}", r.body_mut().read_to_string().unwrap()),
    }
}

fn on_lease(c: &Coordinator, lease: &Lease, call: &str, body: &str) {
    let mut r = http()
        .post(format!("{}/api/leases/{}/{call}", c.base, lease.id))
        .header(experiment::protocol::PROTOCOL_HEADER, experiment::protocol::PROTOCOL_VERSION.to_string())
        .header("x-lease-token", &lease.token)
        .header("content-type", "application/json")
        .send(body.as_bytes())
        .unwrap();
    let status = r.status().as_u16();
    assert_eq!(status, 200, "{call}: {}", r.body_mut().read_to_string().unwrap());
}

/// Claims every trial of a fresh coordinator's only sweep and stores its first `stored` episodes.
fn claim_all_and_store(c: &Coordinator, stored: u32) -> Vec<Lease> {
    let leases: Vec<Lease> = (0..).map_while(|slot| claim(c, slot)).collect();
    for lease in &leases {
        on_lease(c, lease, "episodes", &rows(1, stored));
    }
    leases
}

/// Stores every episode of every trial of the sweep and completes them: the sweep is done.
fn fill(c: &Coordinator, episodes: u32) {
    for lease in claim_all_and_store(c, episodes) {
        on_lease(c, &lease, "complete", "{}");
    }
}

fn delete_sweep(c: &Coordinator, id: i64) -> Value {
    let mut r = http().delete(format!("{}/api/sweeps/{id}", c.base)).header("X-Requested-With", "test").call().unwrap();
    let status = r.status().as_u16();
    let v: Value = r.body_mut().read_json().unwrap();
    assert_eq!(status, 200, "{v}");
    v
}

/// An HTTP/1.1 GET on its own connection (`Connection: close`), read at the test's pace.
struct Download {
    stream: TcpStream,
    head: String,
    /// Body bytes as they came off the wire (chunked framing included).
    wire: Vec<u8>,
}

impl Download {
    fn start(c: &Coordinator, path: &str, accept_gzip: bool) -> Download {
        let mut stream = TcpStream::connect(("127.0.0.1", c.port)).unwrap();
        // 16 KiB: the kernel holds little of the answer the test has not read (and no longer
        // grows the buffer as the reads go).
        let size: libc::c_int = 16 << 10;
        let set = unsafe {
            libc::setsockopt(
                stream.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RCVBUF,
                &size as *const libc::c_int as *const libc::c_void,
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        assert_eq!(set, 0, "setsockopt SO_RCVBUF");
        stream.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let gzip = if accept_gzip { "Accept-Encoding: gzip\r\n" } else { "" };
        write!(stream, "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n{gzip}Connection: close\r\n\r\n", c.port).unwrap();
        let mut d = Download { stream, head: String::new(), wire: Vec::new() };
        while !d.wire.windows(4).any(|w| w == b"\r\n\r\n") {
            assert!(d.read_more(), "the connection closed before the headers: {:?}", String::from_utf8_lossy(&d.wire));
        }
        let end = d.wire.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
        d.head = String::from_utf8(d.wire.drain(..end).collect()).unwrap().to_ascii_lowercase();
        assert!(d.head.starts_with("http/1.1 200"), "{}", d.head);
        assert!(d.head.contains("transfer-encoding: chunked"), "{}", d.head);
        d
    }

    fn header(&self, name: &str) -> Option<&str> {
        self.head.lines().find_map(|l| l.strip_prefix(&format!("{name}: "))).map(str::trim)
    }

    /// One read off the socket; false at its end (closed or reset).
    fn read_more(&mut self) -> bool {
        let mut buf = [0u8; 16 << 10];
        match self.stream.read(&mut buf) {
            Ok(0) => false,
            Ok(n) => {
                self.wire.extend_from_slice(&buf[..n]);
                true
            }
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => false,
            Err(e) => panic!("reading the download: {e}"),
        }
    }

    /// Reads until at least `bytes` of the body came (or it ended).
    fn read_at_least(&mut self, bytes: usize) {
        while self.wire.len() < bytes && self.read_more() {}
    }

    /// Reads to the end of the connection: (the body's bytes, whether it ended with its last
    /// chunk — whole — or was cut off).
    fn finish(mut self) -> (Vec<u8>, bool) {
        while self.read_more() {}
        dechunk(&self.wire)
    }
}

/// A chunked body's data, and whether its last (empty) chunk came.
fn dechunk(mut wire: &[u8]) -> (Vec<u8>, bool) {
    let mut body = Vec::new();
    loop {
        let Some(line_end) = wire.windows(2).position(|w| w == b"\r\n") else { return (body, false) };
        let size = usize::from_str_radix(std::str::from_utf8(&wire[..line_end]).unwrap().split(';').next().unwrap().trim(), 16).unwrap();
        wire = &wire[line_end + 2..];
        if size == 0 {
            return (body, wire.starts_with(b"\r\n"));
        }
        if wire.len() < size + 2 {
            body.extend_from_slice(&wire[..size.min(wire.len())]);
            return (body, false);
        }
        body.extend_from_slice(&wire[..size]);
        wire = &wire[size + 2..];
    }
}

/// The gzip stream's data, and whether it decoded to its end (its trailer checked).
fn gunzip(bytes: &[u8]) -> (Vec<u8>, bool) {
    let mut out = Vec::new();
    let whole = flate2::read::GzDecoder::new(bytes).read_to_end(&mut out).is_ok();
    (out, whole)
}

/// The CSV's rows by trial id: each trial's episodes in the order they came.
fn episodes_by_trial(csv: &str) -> BTreeMap<i64, Vec<u32>> {
    let (header, rows) = parse_csv(csv);
    assert_eq!(&header[..6], ["trial_id", "curriculum", "tactile", "object", "seed", "episode"]);
    let mut by_trial: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    for r in rows {
        by_trial.entry(r[0].parse().unwrap()).or_default().push(r[5].parse().unwrap());
    }
    by_trial
}

/// The rows in the whole lines of a body (cut off mid-row or not), header excluded.
fn rows_in(body: &[u8]) -> usize {
    let text = String::from_utf8_lossy(body);
    match text.rfind('\n') {
        Some(end) => episodes_by_trial(&text[..=end]).values().map(Vec::len).sum(),
        None => 0,
    }
}

#[test]
fn a_csv_download_while_its_sweep_is_deleted_is_whole_or_cut_off_never_short() {
    let dir = temp_dir("csv-delete");
    let c = Coordinator::start(&dir, free_port(), &[]);
    // 64 trials × 1,500 rows ≈ 12 MB of CSV each time; the test reads a little (or, once, a
    // little of the gzip stream), deletes the sweep, then reads the rest. Seen: 22,500–43,500
    // of the 96,000 rows had been sent when the delete cut the export off (what the socket
    // buffers hold); before the fix such a body (of 40 trials) ended cleanly, 200 and last
    // chunk, after 12,000 of 60,000 rows.
    let (trials, episodes) = (64u32, 1500u32);
    let total = (trials * episodes) as usize;
    let mut cut_off = 0;
    for (round, (read_first, gzip)) in [(0usize, false), (64 << 10, false), (1 << 20, false), (64 << 10, true)].into_iter().enumerate() {
        let id = c.post_sweep(&sweep(&format!("delete-{round}"), trials, episodes));
        fill(&c, episodes);
        assert_eq!(c.get(&format!("/api/sweeps/{id}"))["state"], "done");

        let mut d = Download::start(&c, &format!("/api/sweeps/{id}/episodes.csv"), gzip);
        assert_eq!(d.header("content-encoding"), gzip.then_some("gzip"), "{}", d.head);
        d.read_at_least(read_first);
        let read_before_delete = d.wire.len();
        let deleted = delete_sweep(&c, id);
        assert_eq!(deleted["episodes"], total as u64, "the delete removed every row while the download was open: {deleted}");
        let (body, whole) = d.finish();
        let (csv, csv_whole) = if gzip { gunzip(&body) } else { (body, true) };
        let got = rows_in(&csv);
        eprintln!(
            "round {round}: {read_before_delete} body bytes read before the delete; then {} ({} rows of {total}), {}",
            if gzip { "gzip" } else { "plain" },
            got,
            if whole { "whole" } else { "cut off" }
        );
        if whole {
            assert!(csv_whole, "round {round}: the gzip stream ended cleanly in a body that did not");
            assert_eq!(got, total, "round {round}: a clean end after {got} of {total} rows (the sweep was deleted mid-stream)");
        } else {
            assert!(got < total, "round {round}");
            assert!(!(gzip && csv_whole), "round {round}: a body cut off held a whole gzip stream");
            cut_off += 1;
        }
    }
    // Every round deleted with most of the export unsent (the client had read at most 1 MiB of
    // ~12 MB through a 16 KiB buffer): each one must have been cut off.
    assert_eq!(cut_off, 4, "a delete mid-stream cut off every download");
    let log = c.proc.log_text();
    assert!(log.contains("CSV export cut off") && log.contains("deleted meanwhile"), "the coordinator says why:\n{log}");
}

#[test]
fn rows_stored_while_a_csv_streams_are_left_out_of_every_trial_alike() {
    let dir = temp_dir("csv-ingest");
    let c = Coordinator::start(&dir, free_port(), &[]);
    // 64 trials × 1,200 rows ≈ 9 MB listed, about twice what the coordinator's socket buffers
    // hold: the last trials are read after their new rows are stored (before the fix, trials
    // 32–40 of 40 came with all 2,400 rows).
    let (trials, listed, episodes) = (64u32, 1200u32, 2400u32);
    let id = c.post_sweep(&sweep("ingest", trials, episodes));
    let leases = claim_all_and_store(&c, listed);
    assert_eq!(leases.len(), trials as usize);
    let before: Vec<Value> = c.get(&format!("/api/sweeps/{id}/trials"))["trials"].as_array().unwrap().clone();
    assert!(before.iter().all(|t| t["episodes_stored"] == listed), "every trial holds {listed} rows when the download starts");

    let mut d = Download::start(&c, &format!("/api/sweeps/{id}/episodes.csv"), false);
    d.read_at_least(64 << 10);
    let read_before = d.wire.len();
    // Every trial's next rows, the last trials' first: stored before the export reaches them.
    for lease in leases.iter().rev() {
        on_lease(&c, lease, "episodes", &rows(listed + 1, episodes));
    }
    let after = c.get(&format!("/api/sweeps/{id}/trials"));
    assert!(after["trials"].as_array().unwrap().iter().all(|t| t["episodes_stored"] == episodes), "the new rows are stored: {after}");
    let (body, whole) = d.finish();
    assert!(whole, "ingestion while a download streams does not cut it off");
    let by_trial = episodes_by_trial(std::str::from_utf8(&body).unwrap());
    eprintln!("{read_before} body bytes read before {} rows were stored; the body then held {} bytes", trials * (episodes - listed), body.len());
    let expected: Vec<u32> = (1..=listed).collect();
    let mut ids: Vec<i64> = leases.iter().map(|l| l.trial).collect();
    ids.sort();
    assert_eq!(by_trial.keys().copied().collect::<Vec<_>>(), ids, "every trial, once");
    for (trial, eps) in &by_trial {
        assert!(*eps == expected, "trial {trial}: episodes {}..={} ({} rows), not the {listed} listed", eps[0], eps[eps.len() - 1], eps.len());
    }
    // The next download has everything.
    let full = episodes_by_trial(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    assert!(full.values().all(|eps| eps.len() == episodes as usize));
}

#[test]
fn sweep_download_fails_and_keeps_no_file_when_the_coordinator_dies_mid_body() {
    let dir = temp_dir("csv-cli");
    let mut c = Coordinator::start(&dir, free_port(), &[]);
    let (trials, episodes) = (40u32, 1500u32);
    let id = c.post_sweep(&sweep("cli-cut", trials, episodes)).to_string();
    fill(&c, episodes);
    let out = dir.join("download");
    let csv = out.join("episodes.csv");
    let partial = out.join("episodes.csv.partial");

    // The CLI is paused as soon as it writes the CSV, the coordinator killed, the CLI resumed:
    // it reads what the kernel holds, then the connection's end without the body's.
    let mut cut_off = false;
    for attempt in 0..5 {
        let mut cli = Command::new(BIN)
            .args(["sweep", "download", &id, "--out", out.to_str().unwrap(), "--server", &c.base])
            .env_remove("WADDINGTON_ADMIN_TOKEN")
            .env_remove("WADDINGTON_READ_TOKEN")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let end = Instant::now() + Duration::from_secs(60);
        while !partial.exists() && cli.try_wait().unwrap().is_none() {
            assert!(Instant::now() < end, "the CLI never started the CSV");
            std::thread::sleep(Duration::from_millis(1));
        }
        let pid = cli.id() as libc::pid_t;
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        let stopped_with = std::fs::metadata(&partial).map(|m| m.len()).ok();
        c.proc.sigkill();
        unsafe { libc::kill(pid, libc::SIGCONT) };
        let output = cli.wait_with_output().unwrap();
        let said = format!("stdout: {}\nstderr: {}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
        eprintln!("attempt {attempt}: paused with {stopped_with:?} bytes of the CSV written; exit {}", output.status);
        let leftovers: Vec<_> = walk(&out).into_iter().filter(|p| p.extension().is_some_and(|e| e == "partial")).collect();
        assert!(leftovers.is_empty(), "partial files were kept: {leftovers:?}; {said}");
        if csv.exists() {
            // It had the whole CSV before the pause (and then maybe failed on a later file).
            assert_eq!(rows_in(&std::fs::read(&csv).unwrap()), (trials * episodes) as usize, "{said}");
            std::fs::remove_file(&csv).unwrap();
        } else {
            assert!(!output.status.success(), "the download succeeded without its CSV; {said}");
            assert!(said.contains("episodes.csv") && said.contains("cut off"), "the error names the file; {said}");
            cut_off = true;
            break;
        }
        c = Coordinator::start(&dir, c.port, &[]);
    }
    assert!(cut_off, "in five attempts the CLI was never paused mid-body");

    // A coordinator serving again: the download succeeds (its CLI asks for gzip), and its CSV is
    // the one served.
    let c = Coordinator::start(&dir, c.port, &[]);
    let output = Command::new(BIN).args(["sweep", "download", &id, "--out", out.to_str().unwrap(), "--server", &c.base]).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    let leftovers: Vec<_> = walk(&out).into_iter().filter(|p| p.extension().is_some_and(|e| e == "partial")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files
}

#[test]
fn with_accept_encoding_gzip_the_csv_is_gzip_and_decodes_to_the_plain_download() {
    let dir = temp_dir("csv-gzip");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let id = c.post_sweep(&sweep("gzip", 8, 1000));
    fill(&c, 1000);
    let path = format!("/api/sweeps/{id}/episodes.csv");

    let plain = Download::start(&c, &path, false);
    assert_eq!(plain.header("content-encoding"), None, "{}", plain.head);
    let (plain, whole) = plain.finish();
    assert!(whole);
    let gz = Download::start(&c, &path, true);
    assert_eq!(gz.header("content-encoding"), Some("gzip"), "{}", gz.head);
    assert_eq!(gz.header("content-type"), Some("text/csv; charset=utf-8"), "{}", gz.head);
    let (compressed, whole) = gz.finish();
    assert!(whole);
    let (decoded, gz_whole) = gunzip(&compressed);
    assert!(gz_whole, "the gzip stream decodes to its end");
    assert_eq!(decoded, plain, "the same bytes");
    assert_eq!(episodes_by_trial(std::str::from_utf8(&plain).unwrap()).values().map(Vec::len).sum::<usize>(), 8000);
    eprintln!(
        "{} bytes of CSV sent as {} bytes of gzip ({:.1} %)",
        plain.len(),
        compressed.len(),
        100.0 * compressed.len() as f64 / plain.len() as f64
    );
    assert!(compressed.len() * 3 < plain.len(), "compressed to less than a third");

    // The trials and summary are compressed too; the event stream is not.
    for (path, compressed) in [(format!("/api/sweeps/{id}/trials"), true), (format!("/api/sweeps/{id}/summary"), true), ("/api/events".into(), false)]
    {
        let mut stream = TcpStream::connect(("127.0.0.1", c.port)).unwrap();
        stream.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        write!(stream, "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAccept-Encoding: gzip\r\nConnection: close\r\n\r\n", c.port).unwrap();
        let mut head = Vec::new();
        let mut byte = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") && stream.read(&mut byte).unwrap() == 1 {
            head.push(byte[0]);
        }
        let head = String::from_utf8_lossy(&head).to_ascii_lowercase();
        assert!(head.starts_with("http/1.1 200"), "{path}: {head}");
        assert_eq!(head.contains("content-encoding: gzip"), compressed, "{path}: {head}");
    }
}

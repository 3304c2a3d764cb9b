//! The study's files: a clean stop leaves the whole study in the `.db` file alone, and
//! `POST /api/backup` copies it while the coordinator serves — admin only, one at a time, a
//! database that `serve` reads back with every row; with external checkpoints (a replicator
//! such as Litestream runs them) the coordinator runs none, and a replicator's open read
//! transaction does not hold up its stop.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::{episode, TestServer, TINY};
use serde_json::{json, Value};

const ADMIN: [(&str, &str); 1] = [("authorization", "Bearer a-secret")];
const WORKER: (&str, &str) = ("authorization", "Bearer w-secret");

fn wal_of(db: &Path) -> PathBuf {
    PathBuf::from(format!("{}-wal", db.display()))
}

/// A sweep with one trial done (6 rows and a checkpoint) and one running (3 rows, a checkpoint
/// of `checkpoint_bytes`); returns the sweep's id.
fn sweep_with_rows(s: &TestServer, admin: &[(&str, &str)], worker: &[(&str, &str)], checkpoint_bytes: usize) -> i64 {
    let (st, v) = s.send("POST", "/api/sweeps", admin, "application/json", TINY.as_bytes());
    assert_eq!(st, 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    let (done, token, _) = s.claim(worker, "w", 0).unwrap();
    let rows: Vec<Value> = (1..=6).map(|e| episode(e, 10.0 + e as f64, 50.0, 0.5, -100.0 + e as f64)).collect();
    assert_eq!(s.post(&format!("/api/leases/{done}/episodes"), &with_lease(worker, &token), &json!({"episodes": rows})).0, 200);
    assert_eq!(
        s.send(
            "PUT",
            &format!("/api/leases/{done}/checkpoint?episode=6"),
            &with_lease(worker, &token),
            "application/octet-stream",
            &crate::common::checkpoint(6, &[7; 1000])
        )
        .0,
        200
    );
    assert_eq!(s.post(&format!("/api/leases/{done}/complete"), &with_lease(worker, &token), &json!({})).0, 200);
    let (running, token, _) = s.claim(worker, "w", 1).unwrap();
    let rows: Vec<Value> = (1..=3).map(|e| episode(e, 2.0, 0.0, 1.5, -300.0)).collect();
    assert_eq!(s.post(&format!("/api/leases/{running}/episodes"), &with_lease(worker, &token), &json!({"episodes": rows})).0, 200);
    let (st, v) = s.send(
        "PUT",
        &format!("/api/leases/{running}/checkpoint?episode=3"),
        &with_lease(worker, &token),
        "application/octet-stream",
        &crate::common::checkpoint(3, &vec![9; checkpoint_bytes]),
    );
    assert_eq!(st, 200, "{v}");
    id
}

fn with_lease<'a>(worker: &[(&'a str, &'a str)], token: &'a str) -> Vec<(&'a str, &'a str)> {
    [worker, &[("x-lease-token", token)]].concat()
}

/// What a copy must answer as the original did: every row, and each trial's state and stored
/// checkpoint.
fn study(s: &TestServer, id: i64, read: &[(&str, &str)]) -> (String, Vec<Value>) {
    let (st, csv) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv"), read);
    assert_eq!(st, 200, "{csv}");
    let (_, trials) = s.get(&format!("/api/sweeps/{id}/trials"), read);
    let trials =
        trials["trials"].as_array().unwrap().iter().map(|t| json!([t["id"], t["state"], t["episodes_stored"], t["checkpoint_episode"]])).collect();
    (csv, trials)
}

#[test]
fn a_clean_stop_leaves_every_row_in_the_db_file_alone() {
    let mut s = TestServer::start();
    let id = sweep_with_rows(&s, &[], &[], 1000);
    let before = study(&s, id, &[]);
    assert_eq!(before.0.lines().count(), 1 + 9, "a header and 9 rows");
    // Without an admin token a backup still needs a request no cross-site form can make.
    let (st, v) = s.send("POST", "/api/backup", &[], "application/x-www-form-urlencoded", b"a=1");
    assert_eq!((st, v["code"].as_str()), (403, Some("forbidden")), "{v}");
    assert!(std::fs::metadata(wal_of(&s.db)).is_ok_and(|m| m.len() > 0), "the rows sit in the WAL while serving");

    s.stop();
    let wal = std::fs::metadata(wal_of(&s.db)).map(|m| m.len()).unwrap_or(0);
    assert_eq!(wal, 0, "after a clean stop the WAL is empty or gone");
    let elsewhere = tempfile::tempdir().unwrap();
    let copy = elsewhere.path().join("moved.db");
    std::fs::copy(&s.db, &copy).unwrap();
    let moved = TestServer::start_with(|c| c.db = copy);
    assert_eq!(study(&moved, id, &[]), before, "the .db file alone is the whole study");
}

/// Sends a backup request on a raw connection and reads only the answer's head: the body stays
/// unread, so the coordinator is still sending it.
fn backup_held_mid_send(addr: &str) -> (std::net::TcpStream, String) {
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(c, "POST /api/backup HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer a-secret\r\nContent-Length: 0\r\n\r\n").unwrap();
    let mut head = String::new();
    let mut reader = BufReader::new(c.try_clone().unwrap());
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        if line == "\r\n" || line.is_empty() {
            break;
        }
        head.push_str(&line);
    }
    (c, head)
}

fn backup_bytes(s: &TestServer) -> (u16, Option<String>, Option<u64>, Vec<u8>) {
    let mut resp = s.agent.post(format!("{}/api/backup", s.base)).header(ADMIN[0].0, ADMIN[0].1).send_empty().unwrap();
    let header = |name: &str| resp.headers().get(name).map(|v| v.to_str().unwrap().to_string());
    let (content_type, length) = (header("content-type"), header("content-length").map(|l| l.parse().unwrap()));
    (resp.status().as_u16(), content_type, length, resp.body_mut().with_config().limit(u64::MAX).read_to_vec().unwrap())
}

#[test]
fn a_backup_made_while_serving_is_the_whole_study_admin_only_and_one_at_a_time() {
    let s = TestServer::start_with(|c| {
        c.worker_token = Some("w-secret".into());
        c.admin_token = Some("a-secret".into());
    });
    // A 24 MB checkpoint: more than loopback's socket buffers hold, so an unread answer stalls.
    let id = sweep_with_rows(&s, &ADMIN, &[WORKER], 24 << 20);
    let original = study(&s, id, &ADMIN);

    // The admin token, as every admin route asks for it.
    for refused in [&[][..], &[WORKER][..]] {
        let (st, v) = s.send("POST", "/api/backup", refused, "application/json", b"{}");
        assert_eq!((st, v["code"].as_str()), (401, Some("unauthorized")), "{v}");
    }

    // One at a time: while one is being sent, another is refused with a JSON 409.
    let addr = s.base.trim_start_matches("http://").to_string();
    let (held, head) = backup_held_mid_send(&addr);
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    let (st, v) = s.send("POST", "/api/backup", &ADMIN, "application/json", b"{}");
    assert_eq!((st, v["code"].as_str()), (409, Some("conflict")), "{v}");
    assert!(v["message"].as_str().unwrap().contains("one at a time"), "{v}");
    drop(held);

    // Once that client has gone, the next one gets the whole database.
    let end = Instant::now() + Duration::from_secs(30);
    let (status, content_type, length, bytes) = loop {
        let answer = backup_bytes(&s);
        if answer.0 != 409 || Instant::now() > end {
            break answer;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!((status, content_type.as_deref()), (200, Some("application/vnd.sqlite3")));
    assert_eq!(length, Some(bytes.len() as u64));
    assert!(bytes.starts_with(b"SQLite format 3\0"));
    assert!(bytes.len() > 24 << 20, "the checkpoint is in it: {} bytes", bytes.len());
    let temp = server::backup::temp_path(&s.db);
    let end = Instant::now() + Duration::from_secs(10);
    while temp.exists() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!temp.exists(), "the temporary copy is deleted once sent");

    // The copy alone (no -wal beside it) serves every row, as the original does.
    let elsewhere = tempfile::tempdir().unwrap();
    let copy = elsewhere.path().join("restored.db");
    std::fs::write(&copy, &bytes).unwrap();
    let restored = TestServer::start_with(|c| c.db = copy);
    assert_eq!(study(&restored, id, &[]), original);
    let trial = original.1.iter().find(|t| t[2] == 3).expect("the running trial")[0].as_i64().unwrap();
    let (_, t) = restored.get(&format!("/api/trials/{trial}"), &[]);
    assert_eq!(t["checkpoint_episode"], 3, "{t}");
}

fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
}

#[test]
fn with_external_checkpoints_the_coordinator_checkpoints_nothing_and_a_replicators_reader_does_not_hold_its_stop() {
    // The coordinator's own checkpoints: SQLite's automatic one moves a large write into the .db.
    let own = TestServer::start();
    sweep_with_rows(&own, &[], &[], 24 << 20);
    assert!(file_len(&own.db) > 24 << 20, "an automatic checkpoint ran: the .db holds {} bytes", file_len(&own.db));

    // Left to a replicator (Litestream): the write stays in the WAL for it to copy and checkpoint.
    let mut s = TestServer::start_with(|c| c.wal_checkpoints = server::store::WalCheckpoints::External);
    let id = sweep_with_rows(&s, &[], &[], 24 << 20);
    let before = study(&s, id, &[]);
    assert!(
        file_len(&s.db) < 1 << 20 && file_len(&wal_of(&s.db)) > 24 << 20,
        "no automatic checkpoint: .db {} bytes, -wal {}",
        file_len(&s.db),
        file_len(&wal_of(&s.db))
    );

    // A read transaction held open across the stop, as Litestream holds one between its
    // checkpoints: a TRUNCATE would wait for it for the whole busy timeout (10 s), and fail.
    let options = sqlx::sqlite::SqliteConnectOptions::new().filename(&s.db).read_only(true);
    let (reader, tx) = s.rt.block_on(async {
        let pool = sqlx::sqlite::SqlitePoolOptions::new().max_connections(1).connect_with(options).await.unwrap();
        let mut tx = pool.begin().await.unwrap();
        let rows: i64 = sqlx::query_scalar("SELECT count(*) FROM episodes").fetch_one(&mut *tx).await.unwrap();
        assert_eq!(rows, 9);
        (pool, tx)
    });
    let stopping = Instant::now();
    s.stop();
    assert!(stopping.elapsed() < Duration::from_secs(5), "the stop waited {:?} for the reader", stopping.elapsed());
    assert!(file_len(&wal_of(&s.db)) > 24 << 20, "the WAL is left to the replicator");

    // The .db with its -wal, copied together, is the whole study.
    let elsewhere = tempfile::tempdir().unwrap();
    let copy = elsewhere.path().join("with-wal.db");
    std::fs::copy(&s.db, &copy).unwrap();
    std::fs::copy(wal_of(&s.db), wal_of(&copy)).unwrap();
    s.rt.block_on(async {
        tx.rollback().await.unwrap();
        reader.close().await;
    });
    let restored = TestServer::start_with(|c| c.db = copy);
    assert_eq!(study(&restored, id, &[]), before);
}

#[test]
fn a_backup_whose_request_body_comes_after_its_headers_is_sent_whole() {
    let s = TestServer::start_with(|c| c.admin_token = Some("a-secret".into()));
    sweep_with_rows(&s, &ADMIN, &[], 1 << 20);
    let addr = s.base.trim_start_matches("http://").to_string();
    // As `waddington backup` sends it: the headers, then `{}` in a packet of its own. Unread,
    // those two bytes made the closing connection a reset, which cut off the copy in flight.
    for _ in 0..5 {
        let mut c = std::net::TcpStream::connect(&addr).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        c.set_nodelay(true).unwrap();
        write!(c, "POST /api/backup HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer a-secret\r\nContent-Type: application/json\r\nContent-Length: 2\r\nConnection: close\r\n\r\n").unwrap();
        std::thread::sleep(Duration::from_millis(50));
        c.write_all(b"{}").unwrap();
        let mut answer = Vec::new();
        let read = std::io::Read::read_to_end(&mut c, &mut answer);
        let split = answer.windows(4).position(|w| w == b"\r\n\r\n").expect("an answer's head") + 4;
        let head = String::from_utf8_lossy(&answer[..split]).to_lowercase();
        assert!(head.starts_with("http/1.1 200"), "{head}");
        let length: usize = head.lines().find_map(|l| l.strip_prefix("content-length: ")).unwrap().trim().parse().unwrap();
        assert!(read.is_ok(), "{read:?} after {} of {length} bytes", answer.len() - split);
        assert_eq!(answer.len() - split, length, "the whole copy");
        assert!(answer[split..].starts_with(b"SQLite format 3\0"));
    }
}

//! The researcher's console over real HTTP: validating a definition without storing it,
//! resuming a cancelled sweep, deleting a finished one with everything stored for it, and the
//! workers the coordinator has heard from.

use serde_json::{json, Value};

use crate::common::{episode, TestServer, TINY};

/// Without an admin token a DELETE needs this header (no cross-site form can send it).
const XRW: [(&str, &str); 1] = [("x-requested-with", "test")];

fn lease_hdr(token: &str) -> [(&str, &str); 1] {
    [("x-lease-token", token)]
}

#[test]
fn validate_reports_trials_forks_and_cost_and_stores_nothing() {
    let s = TestServer::start();
    let def = json!({"name": "v", "curricula": ["C3", "C4", "C5"], "tactile": ["none"], "objects": ["O1"], "seeds": 2,
                     "episodes": 8, "steps_per_episode": 100});
    let (st, v) = s.post("/api/sweeps/validate", &[], &def);
    assert_eq!(st, 200, "{v}");
    assert_eq!((v["valid"].as_bool(), v["trials"].as_u64(), v["episodes_total"].as_u64()), (Some(true), Some(6), Some(48)));
    // C4 and C5 fork from C3 at the switch (episode 4) on each seed: 4 of 12 halves shared.
    assert_eq!((v["episodes_simulated"].as_u64(), v["samples_simulated"].as_u64()), (Some(32), Some(3200)), "{v}");
    let rate = v["samples_per_core_s"].as_f64().unwrap();
    assert!((v["core_hours"].as_f64().unwrap() - 3200.0 / rate / 3600.0).abs() < 1e-12);
    let list = v["trial_list"].as_array().unwrap();
    assert_eq!(list.len(), 6);
    assert_eq!(list[1]["fork"], json!({"parent_idx": 0, "episode": 4}), "{}", list[1]);
    assert!(list[0]["fork"].is_null());
    assert_eq!(s.get("/api/sweeps", &[]).1["sweeps"], json!([]), "validating stores nothing");

    // The same checks as creation: every bad field named, nothing stored.
    let (st, v) = s.post("/api/sweeps/validate", &[], &json!({"curricula": ["C9"], "episodes": 0}));
    assert_eq!(st, 422, "{v}");
    let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().filter_map(|f| f["field"].as_str()).collect();
    assert!(fields.iter().any(|f| f.starts_with("curricula")) && fields.contains(&"episodes"), "{v}");
    let (st, v) = s.send("POST", "/api/sweeps/validate", &[], "application/json", br#"{"episodes": 4, "episodes": 5}"#);
    assert_eq!(st, 400, "duplicate keys: {v}");
    assert_eq!(s.get("/api/sweeps", &[]).1["sweeps"], json!([]));
}

#[test]
fn a_cancelled_sweep_resumes_and_a_finished_one_is_deleted_with_its_rows_and_ids() {
    let s = TestServer::start();
    let (_, created) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    let id = created["id"].as_i64().unwrap();
    let (_, other) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    let other = other["id"].as_i64().unwrap();

    // One trial gets two rows, then the sweep is cancelled.
    let (lease, token, grant) = s.claim(&[], "w", 0).unwrap();
    let trial = grant["trial"]["id"].as_i64().unwrap();
    let rows = json!({"episodes": [episode(1, 1.0, 0.0, 0.0, -1.0), episode(2, 2.0, 0.0, 0.0, -1.0)]});
    assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &rows).0, 200);
    let (st, v) = s.post(&format!("/api/sweeps/{id}/resume"), &[], &json!({}));
    assert_eq!(st, 409, "an open sweep with nothing cancelled has nothing to resume: {v}");
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &[], &json!({})).0, 200);
    let (st, v) = s.delete(&format!("/api/sweeps/{other}"), &XRW);
    assert_eq!(st, 409, "an open sweep is not deleted: {v}");

    // Resumed: every trial queued again with no attempts, the rows kept, the sweep open.
    let (st, v) = s.post(&format!("/api/sweeps/{id}/resume"), &[], &json!({}));
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["requeued"], 8);
    assert_eq!(v["sweep"]["state"], "running", "it has rows already");
    assert_eq!(v["sweep"]["trials"]["queued"], 8);
    assert_eq!(v["sweep"]["episodes_done"], 2);
    let (_, t) = s.get(&format!("/api/trials/{trial}"), &[]);
    assert_eq!((t["state"].as_str(), t["attempts"].as_i64()), (Some("queued"), Some(0)), "{t}");
    assert_eq!(s.claim(&[], "w", 0).map(|(_, _, g)| g["trial"]["id"].as_i64()), Some(Some(trial)), "the trial with rows comes first again");

    // Deleted once cancelled again: the sweep, its trials and rows are gone; the other stays.
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &[], &json!({})).0, 200);
    let (st, v) = s.delete(&format!("/api/sweeps/{id}"), &XRW);
    assert_eq!(st, 200, "{v}");
    assert_eq!((v["deleted"].as_i64(), v["trials"].as_u64(), v["episodes"].as_u64()), (Some(id), Some(8), Some(2)));
    assert_eq!(s.get(&format!("/api/sweeps/{id}"), &[]).0, 404);
    assert_eq!(s.get(&format!("/api/trials/{trial}"), &[]).0, 404);
    assert_eq!(s.get(&format!("/api/trials/{trial}/episodes"), &[]).0, 404);
    let (_, list) = s.get("/api/sweeps", &[]);
    assert_eq!(list["sweeps"].as_array().unwrap().iter().map(|x| x["id"].as_i64().unwrap()).collect::<Vec<_>>(), [other]);
    assert_eq!(s.delete(&format!("/api/sweeps/{id}"), &XRW).0, 404);

    // The newest sweep deleted: the next one does not take its id, nor its trials' ids, so a
    // `start_from` or a link that named the deleted one cannot mean the new one.
    assert_eq!(s.post(&format!("/api/sweeps/{other}/cancel"), &[], &json!({})).0, 200);
    let (_, t) = s.get(&format!("/api/sweeps/{other}/trials"), &[]);
    let newest_trial = t["trials"].as_array().unwrap().iter().map(|x| x["id"].as_i64().unwrap()).max().unwrap();
    assert_eq!(s.delete(&format!("/api/sweeps/{other}"), &XRW).0, 200);
    let (_, again) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    assert_eq!(again["id"].as_i64(), Some(other + 1), "{again}");
    let (_, t) = s.get(&format!("/api/sweeps/{}/trials", other + 1), &[]);
    let first_trial = t["trials"].as_array().unwrap().iter().map(|x| x["id"].as_i64().unwrap()).min().unwrap();
    assert_eq!(first_trial, newest_trial + 1);
}

#[test]
fn workers_lists_idle_and_busy_workers_and_status_counts_them() {
    let s = TestServer::start();
    assert_eq!(s.get("/api/workers", &[]).1["workers"], json!([]));
    // An idle worker: its claim finds nothing (no sweep yet).
    assert!(s.claim(&[("x-waddington-build", "9.9.9")], "idle-a", 3).is_none());
    let (_, created) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    let id = created["id"].as_i64().unwrap();
    let (lease, token, grant) = s.claim(&[("x-waddington-protocol", "2")], "busy-b", 1).unwrap();
    let hb = [("x-lease-token", token.as_str()), ("x-waddington-worker", "busy-b"), ("x-waddington-build", "1.2.3"), ("x-waddington-protocol", "2")];
    assert_eq!(s.post(&format!("/api/leases/{lease}/heartbeat"), &hb, &json!({})).0, 200);

    let (st, v) = s.get("/api/workers", &[]);
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["connected"], 2);
    let find = |name: &str| -> Value { v["workers"].as_array().unwrap().iter().find(|w| w["name"] == name).cloned().unwrap_or(Value::Null) };
    let (idle, busy) = (find("idle-a"), find("busy-b"));
    assert_eq!((idle["state"].as_str(), idle["slots"].clone(), idle["build"].as_str()), (Some("idle"), json!([3]), Some("9.9.9")), "{idle}");
    assert_eq!(idle["trials"], json!([]));
    assert_eq!((busy["state"].as_str(), busy["protocol"].as_u64(), busy["build"].as_str()), (Some("busy"), Some(2), Some("1.2.3")), "{busy}");
    assert_eq!(busy["trials"], json!([{"trial_id": grant["trial"]["id"], "sweep_id": id, "slot": 1}]));
    assert!(busy["connected"].as_bool().unwrap() && busy["last_contact_s_ago"].as_f64().unwrap() < 30.0);

    let (_, st) = s.get(&format!("/api/sweeps/{id}"), &[]);
    assert_eq!((st["workers_connected"].as_i64(), st["workers_running"].as_i64()), (Some(2), Some(1)), "{st}");
    // A failed call does not count as a contact.
    let bad = [("x-lease-token", "wrong"), ("x-waddington-worker", "stranger")];
    assert_eq!(s.post(&format!("/api/leases/{lease}/heartbeat"), &bad, &json!({})).0, 409);
    assert!(s.get("/api/workers", &[]).1["workers"].as_array().unwrap().iter().all(|w| w["name"] != "stranger"));
    // A lease call on its own lease cannot speak for another (known) worker: idle-a's entry keeps
    // its build, protocol and last contact (hardening round four).
    let before = s.get("/api/workers", &[]).1["workers"].as_array().unwrap().iter().find(|w| w["name"] == "idle-a").cloned().unwrap();
    let forged =
        [("x-lease-token", token.as_str()), ("x-waddington-worker", "idle-a"), ("x-waddington-build", "6.6.6"), ("x-waddington-protocol", "1")];
    assert_eq!(s.post(&format!("/api/leases/{lease}/heartbeat"), &forged, &json!({})).0, 200);
    let after = s.get("/api/workers", &[]).1["workers"].as_array().unwrap().iter().find(|w| w["name"] == "idle-a").cloned().unwrap();
    assert_eq!((after["build"].clone(), after["protocol"].clone()), (before["build"].clone(), before["protocol"].clone()), "{after}");
    assert!(after["last_contact_s_ago"].as_f64() >= before["last_contact_s_ago"].as_f64(), "{before} {after}");
    // Names that would forge log lines or read in another order are refused by name.
    for name in ["w\u{2028}INFO forged", "\u{202E}kcatta", "a\u{200B}b"] {
        let (st, v) = s.post("/api/leases", &[], &json!({"worker": name, "slot": 0}));
        assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("worker")), "{name:?}: {v}");
        let (st, v) =
            s.post("/api/sweeps", &[], &json!({"name": name, "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": 1, "episodes": 1}));
        assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("name")), "{name:?}: {v}");
    }
}

#[test]
fn seeds_are_added_to_a_sweep_with_their_forks_and_bad_ones_are_named() {
    let s = TestServer::start();
    let def =
        json!({"name": "x", "curricula": ["C3", "C4"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 8, "steps_per_episode": 50});
    let (_, created) = s.post("/api/sweeps", &[], &def);
    let id = created["id"].as_i64().unwrap();

    // A count adds the seeds after the largest; their trials fork among themselves.
    let (st, v) = s.post(&format!("/api/sweeps/{id}/seeds"), &[], &json!({"seeds": 1}));
    assert_eq!(st, 200, "{v}");
    assert_eq!((v["added"].as_u64(), v["seeds"].clone()), (Some(2), json!([2])));
    assert_eq!((v["sweep"]["trials"]["total"].as_u64(), v["sweep"]["episodes_total"].as_u64()), (Some(4), Some(32)));
    assert_eq!(v["sweep"]["definition"]["seeds"], json!([1, 2]));
    assert_eq!(v["sweep"]["episodes_simulated"], 32 - 2 * 4, "C4 forks from C3 at the switch on both seeds");
    let (_, trials) = s.get(&format!("/api/sweeps/{id}/trials"), &[]);
    let trials = trials["trials"].as_array().unwrap();
    let of = |seed: u64, c: &str| trials.iter().find(|t| t["seed"] == seed && t["curriculum"] == c).unwrap().clone();
    assert_eq!(of(2, "C4")["fork_parent"], of(2, "C3")["id"], "{trials:?}");
    assert_eq!(of(1, "C4")["fork_parent"], of(1, "C3")["id"]);

    // Bad seeds are named and change nothing.
    for (body, why) in [
        (json!({"seeds": [2]}), "already"),
        (json!({"seeds": [7, 7]}), "twice"),
        (json!({"seeds": 0}), "count"),
        (json!({"seeds": []}), "list"),
        (json!({"seeds": [u64::MAX]}), "at most"),
    ] {
        let (st, v) = s.post(&format!("/api/sweeps/{id}/seeds"), &[], &body);
        assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("seeds")), "{body}: {v}");
        assert!(v["fields"][0]["message"].as_str().unwrap().contains(why), "{body}: {v}");
    }
    let (st, v) = s.post(&format!("/api/sweeps/{id}/seeds"), &[], &json!({"seeds": [3], "extra": 1}));
    assert_eq!(st, 422, "an unknown key: {v}");
    assert_eq!(s.get(&format!("/api/sweeps/{id}"), &[]).1["trials"]["total"], 4);

    // A cancelled sweep is resumed before it grows.
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &[], &json!({})).0, 200);
    assert_eq!(s.post(&format!("/api/sweeps/{id}/seeds"), &[], &json!({"seeds": [3]})).0, 409);
    assert_eq!(s.post("/api/sweeps/99/seeds", &[], &json!({"seeds": [3]})).0, 404);
}

#[test]
fn tags_and_a_note_label_a_sweep_filter_the_list_and_bad_ones_change_nothing() {
    let s = TestServer::start();
    let mut def: Value = serde_json::from_str(TINY).unwrap();
    def["tags"] = json!(["screen", "kl:0.01"]);
    def["note"] = json!("first look\nat the KL limit");
    let (st, a) = s.post("/api/sweeps", &[], &def);
    assert_eq!(st, 201, "{a}");
    let a = a["id"].as_i64().unwrap();
    let (_, b) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    let b = b["id"].as_i64().unwrap();
    let (_, v) = s.get(&format!("/api/sweeps/{a}"), &[]);
    assert_eq!((v["tags"].clone(), v["note"].clone()), (json!(["screen", "kl:0.01"]), json!("first look\nat the KL limit")));
    assert!(v["definition"].get("tags").is_none(), "labels are not part of the definition: {}", v["definition"]);

    let ids = |query: &str| -> Vec<i64> {
        let (st, v) = s.get(&format!("/api/sweeps{query}"), &[]);
        assert_eq!(st, 200, "{query}: {v}");
        v["sweeps"].as_array().unwrap().iter().map(|s| s["id"].as_i64().unwrap()).collect()
    };
    assert_eq!(ids(""), [b, a]);
    assert_eq!(ids("?tag=screen"), [a]);
    assert_eq!(ids("?tag=kl%3A0.01"), [a]);
    assert_eq!(ids("?tag=other"), Vec::<i64>::new());
    assert_eq!(ids("?state=queued"), [b, a]);
    assert_eq!(ids("?state=done"), Vec::<i64>::new());
    let (st, v) = s.get("/api/sweeps?state=finished", &[]);
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("state")), "{v}");
    assert_eq!(s.get("/api/sweeps?colour=red", &[]).0, 400, "an unknown filter is refused, not ignored");

    // PATCH replaces what it names and keeps the rest.
    let (st, v) = s.send("PATCH", &format!("/api/sweeps/{b}"), &XRW, "application/json", br#"{"tags": ["baseline"]}"#);
    assert_eq!(st, 200, "{v}");
    assert_eq!((v["tags"].clone(), v["note"].clone()), (json!(["baseline"]), json!("")));
    let (st, v) = s.send("PATCH", &format!("/api/sweeps/{a}"), &XRW, "application/json", br#"{"note": "kept"}"#);
    assert_eq!((st, v["tags"].clone(), v["note"].clone()), (200, json!(["screen", "kl:0.01"]), json!("kept")));
    assert_eq!(ids("?tag=baseline"), [b]);

    // Bad labels: every bad field named, nothing stored, at creation and on PATCH.
    let (st, v) = s.send("PATCH", &format!("/api/sweeps/{a}"), &XRW, "application/json", br#"{"tags": ["ok", "no spaces"], "note": "bell\u0007"}"#);
    assert_eq!(st, 422, "{v}");
    let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().filter_map(|f| f["field"].as_str()).collect();
    assert_eq!(fields, ["tags[1]", "note"], "{v}");
    let (st, v) = s.send("PATCH", &format!("/api/sweeps/{a}"), &XRW, "application/json", br#"{"colour": "red"}"#);
    assert!((400..500).contains(&st) && v.to_string().contains("colour"), "{st} {v}");
    // An array is not a set of labels (serde would read `[tags, note]` as the struct).
    let (st, v) = s.send("PATCH", &format!("/api/sweeps/{a}"), &XRW, "application/json", b"[null, null]");
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("body")), "{v}");
    let (_, v) = s.get(&format!("/api/sweeps/{a}"), &[]);
    assert_eq!((v["tags"].clone(), v["note"].clone()), (json!(["screen", "kl:0.01"]), json!("kept")), "a refused PATCH changes nothing");
    def["tags"] = json!(["a", "a"]);
    let (st, v) = s.post("/api/sweeps", &[], &def);
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("tags[1]")), "{v}");
    assert_eq!(ids(""), [b, a], "a refused sweep is not stored");
    assert_eq!(s.send("PATCH", "/api/sweeps/999", &XRW, "application/json", br#"{"note": "x"}"#).0, 404);
}

#[test]
fn episodes_csv_keeps_the_trials_its_filters_name_and_names_a_filter_nothing_matches() {
    let s = TestServer::start();
    let (_, created) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    let id = created["id"].as_i64().unwrap();
    // Two trials get a row each.
    let mut trials = Vec::new();
    for slot in 0..2 {
        let (lease, token, grant) = s.claim(&[], "w", slot).unwrap();
        let trial = grant["trial"]["id"].as_i64().unwrap();
        let (_, t) = s.get(&format!("/api/trials/{trial}"), &[]);
        trials.push((trial, t["curriculum"].as_str().unwrap().to_string(), t["tactile"].as_str().unwrap().to_string()));
        let rows = json!({"episodes": [episode(1, 1.0, 0.0, 0.0, -1.0)]});
        assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &rows).0, 200);
    }
    let rows = |query: &str| -> Vec<String> {
        let (st, text) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv{query}"), &[]);
        assert_eq!(st, 200, "{query}: {text}");
        text.lines().skip(1).map(str::to_string).collect()
    };
    assert_eq!(rows("").len(), 2);
    let (first, curriculum, tactile) = &trials[0];
    let one = rows(&format!("?trial={first}"));
    assert_eq!(one.len(), 1);
    let (_, all) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv"), &[]);
    assert!(all.contains(&one[0]), "a filtered row is the unfiltered row");
    let expected = trials.iter().filter(|(_, c, t)| c == curriculum && t == tactile).count();
    assert_eq!(rows(&format!("?curriculum={curriculum}&tactile={tactile}")).len(), expected);
    // A filter nothing matches is named with the values the sweep has; an unknown one is refused.
    let (st, v) = s.get(&format!("/api/sweeps/{id}/episodes.csv?curriculum=C9&seed=77"), &[]);
    assert_eq!(st, 422, "{v}");
    let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().filter_map(|f| f["field"].as_str()).collect();
    assert_eq!(fields, ["curriculum", "seed"], "{v}");
    assert!(v["fields"][0]["message"].as_str().unwrap().contains("C1, C3"), "{v}");
    assert_eq!(s.get(&format!("/api/sweeps/{id}/episodes.csv?curriculm=C1"), &[]).0, 400);
}

//! The coordinator over real HTTP on a loopback port, with a real SQLite file: the worker
//! protocol driven by plain calls, validation, auth, and api.yaml against the router.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::time::Duration;

use crate::common::{self, episode, TestServer, TINY};
use serde_json::{json, Value};

fn lease_hdr(token: &str) -> [(&str, &str); 1] {
    [("x-lease-token", token)]
}

fn create_tiny(s: &TestServer) -> i64 {
    let (status, v) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    assert_eq!(status, 201, "{v}");
    v["id"].as_i64().unwrap()
}

#[test]
fn tiny_sweep_is_created_with_eight_trials_and_reported_queued() {
    let s = TestServer::start();
    let (status, v) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["trials"], 8);
    assert_eq!(v["episodes_total"], 48);
    let id = v["id"].as_i64().unwrap();
    let (status, st) = s.get(&format!("/api/sweeps/{id}"), &[]);
    assert_eq!(status, 200);
    assert_eq!(st["name"], "tiny");
    assert_eq!(st["state"], "queued");
    assert_eq!(st["trials"], json!({"total": 8, "queued": 8, "running": 0, "done": 0, "failed": 0, "cancelled": 0}));
    assert_eq!((st["episodes_done"].as_i64(), st["episodes_total"].as_i64()), (Some(0), Some(48)));
    let (_, list) = s.get("/api/sweeps", &[]);
    assert_eq!(list["sweeps"].as_array().unwrap().len(), 1);
    let (_, trials) = s.get(&format!("/api/sweeps/{id}/trials"), &[]);
    let trials = trials["trials"].as_array().unwrap();
    let cells: BTreeSet<_> = trials.iter().map(|t| format!("{}/{}/{}/{}", t["curriculum"], t["tactile"], t["object"], t["seed"])).collect();
    assert_eq!(cells.len(), 8);
}

#[test]
fn presets_are_accepted_and_overridden_by_fields() {
    let s = TestServer::start();
    let (status, v) = s.post("/api/sweeps", &[], &json!({"preset": "paper"}));
    assert_eq!((status, v["trials"].as_i64()), (201, Some(2400)), "{v}");
    // The quick preset is tuned in experiment::sweep; the answer must follow it, with seeds overridden.
    let quick = experiment::sweep::SweepRequest { seeds: Some(experiment::sweep::Seeds::Count(1)), ..experiment::sweep::SweepRequest::quick() }
        .resolve()
        .unwrap();
    let (status, v) = s.post("/api/sweeps", &[], &json!({"preset": "quick", "name": "q", "seeds": 1}));
    assert_eq!((status, v["trials"].as_u64()), (201, Some(quick.trial_count())), "{v}");
    assert_eq!(v["name"], "q");
    assert_eq!(v["definition"]["seeds"], json!([1]));
    assert_eq!(v["definition"]["variants"][0]["ppo"]["learning_rate"], quick.variants[0].ppo.learning_rate);
    assert_eq!(v["definition"]["episodes"], quick.episodes);
}

/// A worker's whole life over HTTP: lease, stream metrics (with a retry), checkpoint,
/// complete; then a stale lease is refused and everything shows in status, CSV and summary.
#[test]
fn worker_protocol_runs_a_sweep_to_done_over_http() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let mut leases = 0;
    while let Some((lease, token, grant)) = s.claim(&[], "host-a", 0) {
        leases += 1;
        assert_eq!(grant["spec"]["episodes"], 6);
        assert_eq!(grant["spec"]["steps_per_episode"], 50);
        assert!(grant["checkpoint"].is_null());
        let seed = grant["spec"]["seed"].as_f64().unwrap();
        let c1 = grant["spec"]["curriculum"]["id"] == "C1";
        let hb = s.post(&format!("/api/leases/{lease}/heartbeat"), &lease_hdr(&token), &json!({"episode": 0}));
        assert_eq!(hb.0, 200, "{}", hb.1);
        let eps = |range: std::ops::RangeInclusive<u32>| -> Value {
            let rows: Vec<Value> = range
                .map(|e| episode(e, seed + if c1 { 0.0 } else { 10.0 } + e as f64, 10.0 * e as f64, 0.5 * e as f64, -300.0 + e as f64))
                .collect();
            json!({ "episodes": rows })
        };
        let (st, r) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &eps(1..=4));
        assert_eq!((st, r["inserted"].as_i64()), (200, Some(4)), "{r}");
        // The answer was "lost": the worker re-sends with more.
        let (st, r) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &eps(1..=6));
        assert_eq!((st, r["inserted"].as_i64(), r["duplicates"].as_i64(), r["episodes_stored"].as_i64()), (200, Some(2), Some(4), Some(6)));
        let weights = common::checkpoint(6, b"\x00\x01weights");
        let ck = s.send("PUT", &format!("/api/leases/{lease}/checkpoint?episode=6"), &lease_hdr(&token), "application/octet-stream", &weights);
        assert_eq!(ck.0, 200, "{}", ck.1);
        let (st, bytes, ep) = s.get_bytes(&format!("/api/leases/{lease}/checkpoint"), &lease_hdr(&token));
        assert_eq!((st, bytes.as_slice(), ep.as_deref()), (200, &weights[..], Some("6")));
        let (st, end) = s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({}));
        assert_eq!((st, end["trial_state"].as_str()), (200, Some("done")), "{end}");
        // The lease is spent: every further call is a 409 telling the worker to drop it.
        let (st, e) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &eps(1..=1));
        assert_eq!((st, e["code"].as_str(), e["lease_state"].as_str()), (409, Some("lease_not_current"), Some("completed")));
    }
    assert_eq!(leases, 8);

    let (_, st) = s.get(&format!("/api/sweeps/{id}"), &[]);
    assert_eq!(st["state"], "done");
    assert_eq!(st["trials"]["done"], 8);
    assert_eq!(st["episodes_done"], 48);
    assert!(st["throughput_episodes_per_s"].as_f64().unwrap() > 0.0);

    let (status, csv) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv"), &[]);
    assert_eq!(status, 200);
    let lines: Vec<_> = csv.lines().collect();
    assert!(lines[0].starts_with("trial_id,curriculum,tactile,object,seed,episode,lr_schedule,variant,c_r,c_l,"), "{}", lines[0]);
    assert!(lines[1].starts_with("1,C1,none,O1,1,1,piecewise,,0.51,0.49,"), "{}", lines[1]);
    assert_eq!(lines.len(), 1 + 48);
    assert_eq!(lines[1].split(',').count(), lines[0].split(',').count());

    let (status, sum) = s.get(&format!("/api/sweeps/{id}/summary?every=3"), &[]);
    assert_eq!(status, 200, "{sum}");
    assert_eq!(sum["checkpoints"], json!([3, 6]));
    assert_eq!(sum["groups"].as_array().unwrap().len(), 4);
    let g = &sum["groups"][0];
    assert_eq!(g["points"][1]["lift_success_pct"]["count"], 2);
    assert_eq!(g["points"][1]["lift_success_pct"]["mean"], 60.0);
    assert_eq!(sum["finals"].as_array().unwrap().len(), 8);

    let (_, trial) = s.get("/api/trials/1", &[]);
    assert_eq!((trial["state"].as_str(), trial["last_episode"].as_i64()), (Some("done"), Some(6)));
    assert_eq!(trial["spec"]["episodes"], 6);
    let (_, eps) = s.get("/api/trials/1/episodes", &[]);
    assert_eq!(eps["episodes"].as_array().unwrap().len(), 6);
    assert!(eps["episodes"][0]["minibatch_steps"].is_null(), "a row without the column reads back as null");
}

/// The update's minibatch steps: stored from builds that record them, null (JSON) and empty
/// (CSV) in rows of builds that do not.
#[test]
fn minibatch_steps_are_stored_where_sent_and_null_where_not() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let (lease, token, grant) = s.claim(&[], "w", 0).unwrap();
    let rows: Vec<Value> = (1..=6)
        .map(|e| {
            let mut row = episode(e, 1.0, 1.0, 1.0, -1.0);
            if e > 3 {
                row["minibatch_steps"] = json!(620 - e);
            }
            row
        })
        .collect();
    let (st, r) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({ "episodes": rows }));
    assert_eq!(st, 200, "{r}");
    let (_, eps) = s.get(&format!("/api/trials/{}/episodes", grant["trial"]["id"]), &[]);
    let steps: Vec<Value> = eps["episodes"].as_array().unwrap().iter().map(|m| m["minibatch_steps"].clone()).collect();
    assert_eq!(steps, [json!(null), json!(null), json!(null), json!(616), json!(615), json!(614)]);
    let (_, csv) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv"), &[]);
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].ends_with(",clip_frac,minibatch_steps"), "{}", lines[0]);
    let last = |l: &str| l.rsplit(',').next().unwrap().to_string();
    assert_eq!(lines[1..].iter().map(|l| last(l)).collect::<Vec<_>>(), ["", "", "", "616", "615", "614"]);
}

#[test]
fn figures_answer_svg_or_json_errors() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let (status, e) = s.get(&format!("/api/sweeps/{id}/figures/waddington.svg"), &[]);
    assert_eq!((status, e["code"].as_str()), (409, Some("no_data")), "{e}");
    let (status, e) = s.get(&format!("/api/sweeps/{id}/figures/pie-chart.svg"), &[]);
    assert_eq!((status, e["code"].as_str()), (404, Some("not_found")));
    let (lease, token, _) = s.claim(&[], "w", 0).unwrap();
    let rows: Vec<Value> = (1..=6).map(|e| episode(e, 20.0, 50.0, 1.0, -100.0)).collect();
    s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({ "episodes": rows }));
    for f in figures::Figure::ALL.map(figures::Figure::name) {
        let mut resp = s.agent.get(format!("{}/api/sweeps/{id}/figures/{f}.svg", s.base)).call().unwrap();
        let status = resp.status().as_u16();
        let ct = resp.headers().get("content-type").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
        let body = resp.body_mut().read_to_string().unwrap();
        // The drawing is another crate's: either an SVG, or our JSON error shape.
        if status == 200 {
            assert_eq!(ct, "image/svg+xml");
            assert!(body.contains("<svg"), "{f}");
        } else {
            let v: Value = serde_json::from_str(&body).unwrap_or_else(|_| panic!("{f}: {status} {body}"));
            assert!(v["code"].is_string() && v["message"].is_string(), "{f}: {v}");
        }
    }
}

/// The attributes of each `<g class="trial-dot" …>` of the hold figure.
fn hold_dots(svg: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    svg.split("<g class=\"trial-dot\"")
        .skip(1)
        .map(|rest| {
            let tag = &rest[..rest.find('>').unwrap()];
            tag.split("\" ").filter_map(|kv| kv.trim().split_once("=\"")).map(|(k, v)| (k.to_string(), v.trim_end_matches('"').to_string())).collect()
        })
        .collect()
}

#[test]
fn hold_figure_draws_each_final_with_a_measured_grasp_where_the_summary_lists_it() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let (status, e) = s.get(&format!("/api/sweeps/{id}/figures/hold.svg"), &[]);
    assert_eq!((status, e["code"].as_str()), (409, Some("no_data")), "{e}");
    // Eight trials; seed 1's worker measures the grasp (10 % per trial id), seed 2's predates it.
    while let Some((lease, token, grant)) = s.claim(&[], "w", 0) {
        let trial = grant["trial"]["id"].as_i64().unwrap();
        let measured = grant["spec"]["seed"] == 1;
        let rows: Vec<Value> = (1..=6)
            .map(|e| {
                let mut row = episode(e, 20.0, 5.0 * trial as f64 + e as f64, 1.0, -100.0);
                if measured {
                    row["grasp_pct"] = json!(10.0 * trial as f64 + 0.25 * e as f64);
                }
                row
            })
            .collect();
        assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({ "episodes": rows })).0, 200);
        assert_eq!(s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({})).0, 200);
    }
    let (_, sum) = s.get(&format!("/api/sweeps/{id}/summary"), &[]);
    let finals = sum["finals"].as_array().unwrap();
    assert_eq!(finals.len(), 8);
    let measured: Vec<&Value> = finals.iter().filter(|f| f["seed"] == 1).collect();
    for f in finals {
        let want = if f["seed"] == 1 { json!(10.0 * f["trial_id"].as_f64().unwrap() + 1.5) } else { Value::Null };
        assert_eq!(f["grasp_pct"], want, "{f}");
    }
    assert!(sum["anova"].as_array().unwrap().iter().any(|a| a["metric"] == "grasp_pct" && a["n"] == 2));

    let (status, svg) = s.get_text(&format!("/api/sweeps/{id}/figures/hold.svg"), &[]);
    assert_eq!(status, 200, "{svg}");
    assert!(svg.contains("data-figure=\"hold\" data-complete=\"true\""));
    let dots = hold_dots(&svg);
    assert_eq!(dots.len(), 4, "one dot per trial with a measured grasp");
    for f in measured {
        let dot = dots.iter().find(|d| d["data-trial"].parse::<i64>().ok() == f["trial_id"].as_i64()).unwrap_or_else(|| panic!("no dot for {f}"));
        assert_eq!(dot["data-curriculum"], f["curriculum"].as_str().unwrap());
        assert_eq!(dot["data-tactile"], f["tactile"].as_str().unwrap());
        assert_eq!(dot["data-grasp-pct"].parse::<f64>().unwrap(), f["grasp_pct"].as_f64().unwrap());
        assert_eq!(dot["data-lift-success-pct"].parse::<f64>().unwrap(), f["lift_success_pct"].as_f64().unwrap());
    }
    assert!(svg.contains("class=\"left-out\" data-trials=\"4\"") && svg.contains("4 trials left out"), "the figure says how many it left out");
}

/// Everything in the database that a refused request could have changed.
fn snapshot(s: &TestServer) -> Value {
    let (_, sweeps) = s.get("/api/sweeps", &[]);
    let mut trials = Vec::new();
    for sw in sweeps["sweeps"].as_array().unwrap() {
        let (_, t) = s.get(&format!("/api/sweeps/{}/trials", sw["id"]), &[]);
        trials.push(t);
    }
    let mut sweeps = sweeps;
    for sw in sweeps["sweeps"].as_array_mut().unwrap() {
        sw["throughput_episodes_per_s"] = Value::Null;
        sw["eta_s"] = Value::Null;
    }
    json!({"sweeps": sweeps, "trials": trials})
}

#[test]
fn bad_sweep_definitions_get_json_errors_naming_the_field_and_change_nothing() {
    let s = TestServer::start_with(|c| c.max_body_bytes = 64 << 10);
    create_tiny(&s);
    let before = snapshot(&s);
    let tiny: Value = serde_json::from_str(TINY).unwrap();
    let with = |k: &str, v: Value| {
        let mut t = tiny.clone();
        t[k] = v;
        t.to_string()
    };
    let cases: Vec<(String, u16, &str, &str)> = vec![
        ("{\"name\": \"x\",".to_string(), 400, "malformed_json", ""),
        ("\"just a string\"".to_string(), 422, "invalid", "body"),
        (with("episodes", json!(-5)), 422, "invalid", "episodes"),
        (with("episodes", json!(0)), 422, "invalid", "episodes"),
        (with("episodes", json!(1_000_000)), 422, "invalid", "episodes"),
        (with("seeds", json!(-1)), 422, "invalid", "seeds"),
        (with("seeds", json!(0)), 422, "invalid", "seeds"),
        (with("seeds", json!([1, 1])), 422, "invalid", "seeds[1]"),
        (with("curricula", json!(["C1", "C9"])), 422, "invalid", "curricula[1]"),
        (with("tactile", json!(["smell"])), 422, "invalid", "tactile[0]"),
        (with("objects", json!(["O5"])), 422, "invalid", "objects[0]"),
        (with("lr_schedule", json!("cosine")), 422, "invalid", "lr_schedule"),
        (with("steps_per_episode", json!(0)), 422, "invalid", "steps_per_episode"),
        (with("ppo", json!({"gamma": 1.5})), 422, "invalid", "ppo.gamma"),
        (with("ppo", json!({"warp": 1})), 422, "invalid", "ppo"),
        (with("colour", json!("red")), 422, "invalid", "colour"),
        (with("preset", json!("huge")), 422, "invalid", "preset"),
        (
            with(
                "curricula",
                json!([{"id": "mine", "phases": [{"episodes": 3, "c_r": 0.51, "c_l": 0.0}, {"episodes": 2, "c_r": 0.0, "c_l": 0.49}]}]),
            ),
            422,
            "invalid",
            "curricula[0].phases",
        ),
        (
            with("curricula", json!([{"id": "mine", "phases": [{"episodes": 6, "c_r": 1e300, "c_l": 0.0}]}])),
            422,
            "invalid",
            "curricula[0].phases[0].c_r",
        ),
        // A typo in a phase is refused, not read as a fixed phase; so is a bad criterion.
        (
            with(
                "curricula",
                json!([{"id": "mine", "phases": [{"episodes": 3, "c_r": 0.0, "c_l": 0.49, "untill": {}}, {"episodes": 3, "c_r": 0.5, "c_l": 0.49}]}]),
            ),
            422,
            "invalid",
            "curricula[0]",
        ),
        (
            with(
                "curricula",
                json!([{"id": "mine", "phases": [
                    {"episodes": 3, "c_r": 0.0, "c_l": 0.49, "until": {"metric": "lift", "window": 2, "at_least": 80}},
                    {"episodes": 3, "c_r": 0.5, "c_l": 0.49}
                ]}]),
            ),
            422,
            "invalid",
            "curricula[0].phases[0].until.metric",
        ),
        (json!({"preset": "paper", "seeds": 1000}).to_string(), 422, "invalid", "trials"),
        (TINY.replace("\"episodes\": 6", "\"episodes\": 1e999"), 400, "malformed_json", ""),
        (with("episodes", json!("NaN")), 422, "invalid", "episodes"),
    ];
    for (body, status, code, field) in cases {
        let (got, v) = s.send("POST", "/api/sweeps", &[], "application/json", body.as_bytes());
        assert_eq!(got, status, "{body} → {v}");
        assert_eq!(v["code"], code, "{body} → {v}");
        assert!(v["message"].as_str().is_some_and(|m| !m.is_empty()), "{v}");
        if !field.is_empty() {
            let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().map(|f| f["field"].as_str().unwrap()).collect();
            assert!(fields.iter().any(|f| f.starts_with(field)), "{body}: wanted {field}, got {fields:?}");
        }
    }
    // The typo's message says where and what.
    let typo = with(
        "curricula",
        json!([{"id": "m", "phases": [{"episodes": 3, "c_r": 0.0, "c_l": 0.49, "untill": {}}, {"episodes": 3, "c_r": 0.5, "c_l": 0.49}]}]),
    );
    let (_, v) = s.send("POST", "/api/sweeps", &[], "application/json", typo.as_bytes());
    assert_eq!(v["fields"][0]["field"], "curricula[0].phases[0].untill", "{v}");
    let says = v["fields"][0]["message"].as_str().unwrap_or_default();
    assert!(says.starts_with("is not a field here; the fields are ") && says.contains("until"), "{v}");
    // Refusals say what the field accepts and what it got, never serde's type names.
    for (field, value, says) in [
        ("episodes", json!(-6), "must be a whole number from 0 to 4294967295, not -6"),
        ("seeds", json!(-2), "must be a number of seeds (a whole number, 1 or more) or an array of distinct seeds, each 1 or more, not -2"),
        ("steps_per_episode", json!("many"), "must be a whole number from 0 to 4294967295, not the string \"many\""),
        ("tactile", json!("none"), "must be an array, not the string \"none\""),
        ("fork", json!("yes"), "must be true or false, not the string \"yes\""),
    ] {
        let (got, v) = s.send("POST", "/api/sweeps", &[], "application/json", with(field, value.clone()).as_bytes());
        assert_eq!(got, 422, "{field}: {value} → {v}");
        assert_eq!((v["fields"][0]["field"].as_str(), v["fields"][0]["message"].as_str()), (Some(field), Some(says)), "{v}");
    }
    // A wrong type does not hide the body's other errors.
    let mut many: Value = serde_json::from_str(TINY).unwrap();
    many["episodes"] = json!("six");
    many["seeds"] = json!(-2);
    many["curricula"] = json!([{"id": "mine", "phases": [{"episodes": "3", "c_r": 0.0, "c_l": 0.49}]}]);
    let (got, v) = s.send("POST", "/api/sweeps", &[], "application/json", many.to_string().as_bytes());
    assert_eq!(got, 422, "{v}");
    let fields: BTreeSet<&str> = v["fields"].as_array().unwrap().iter().filter_map(|f| f["field"].as_str()).collect();
    assert_eq!(fields, BTreeSet::from(["curricula[0].phases[0].episodes", "episodes", "seeds"]), "{v}");
    assert!(!v.to_string().contains("u32") && !v.to_string().contains("untagged"), "{v}");
    // Not JSON at all, a wrong content type, an oversized body.
    let (got, v) = s.send("POST", "/api/sweeps", &[], "text/plain", TINY.as_bytes());
    assert_eq!((got, v["code"].as_str()), (415, Some("unsupported_media_type")));
    let huge = format!("{{\"name\": \"{}\"}}", "x".repeat(100 << 10));
    let (got, v) = s.send("POST", "/api/sweeps", &[], "application/json", huge.as_bytes());
    assert_eq!((got, v["code"].as_str()), (413, Some("payload_too_large")), "{v}");
    assert_eq!(snapshot(&s), before, "refused requests changed the database");
}

#[test]
fn bad_worker_calls_are_refused_and_change_nothing() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let (lease, token, _) = s.claim(&[], "w", 0).unwrap();
    let good = json!({"episodes": [episode(1, 1.0, 1.0, 1.0, 1.0)]});
    assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &good).0, 200);
    let before = snapshot(&s);
    let path = format!("/api/leases/{lease}/episodes");
    let mut nan_row = episode(2, 1.0, 1.0, 1.0, 1.0);
    nan_row["rotations"] = json!("NaN");
    let with_steps = |steps: Value| {
        let mut row = episode(2, 1.0, 1.0, 1.0, 1.0);
        row["minibatch_steps"] = steps;
        json!({"episodes": [row]})
    };
    let cases: Vec<(Value, u16, &str)> = vec![
        (with_steps(json!(-1)), 422, "episodes[0].minibatch_steps"),
        (with_steps(json!(2.5)), 422, "episodes[0].minibatch_steps"),
        (with_steps(json!(200_000_000)), 422, "episodes[0].minibatch_steps"),
        (json!({"episodes": [episode(7, 1.0, 1.0, 1.0, 1.0)]}), 422, "episodes[0].episode"),
        (json!({"episodes": [episode(0, 1.0, 1.0, 1.0, 1.0)]}), 422, "episodes[0].episode"),
        (json!({"episodes": [nan_row]}), 422, "episodes[0].rotations"),
        (json!({"episodes": [{"episode": -1}]}), 422, "episodes[0].episode"),
        (json!({"rows": []}), 422, "episodes"),
    ];
    for (body, status, field) in cases {
        let (got, v) = s.post(&path, &lease_hdr(&token), &body);
        assert_eq!(got, status, "{body} → {v}");
        let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().map(|f| f["field"].as_str().unwrap()).collect();
        assert!(fields.iter().any(|f| f.starts_with(field)), "{body}: wanted {field}, got {fields:?}");
    }
    assert_eq!(s.send("POST", &path, &lease_hdr(&token), "application/json", b"{\"episodes\": [").0, 400);
    // No lease token, a wrong one, an unknown lease, a bad id, a bad claim.
    assert_eq!(s.post(&path, &[], &good).1["code"], "bad_request");
    assert_eq!(s.post(&path, &lease_hdr("nope"), &good).0, 409);
    assert_eq!(s.post("/api/leases/999/episodes", &lease_hdr(&token), &good).1["code"], "not_found");
    assert_eq!(s.post("/api/leases/abc/episodes", &lease_hdr(&token), &good).1["code"], "bad_request");
    assert_eq!(s.post("/api/leases", &[], &json!({"worker": "", "slot": 0})).1["fields"][0]["field"], "worker");
    assert_eq!(s.post("/api/leases", &[], &json!({"worker": "w", "slot": -1})).1["fields"][0]["field"], "slot");
    let put_checkpoint = |episode: u32, body: &[u8]| {
        s.send("PUT", &format!("/api/leases/{lease}/checkpoint?episode={episode}"), &lease_hdr(&token), "application/octet-stream", body)
    };
    let ck = put_checkpoint(99, &common::checkpoint(99, b"x"));
    assert_eq!(ck.1["fields"][0]["field"], "episode");
    // A checkpoint labelled with another episode than its own, or one with no header, is refused
    // and never stored (hardening round four: a worker resuming from it failed the trial).
    let ck = put_checkpoint(1, &common::checkpoint(2, b"x"));
    assert_eq!((ck.0, ck.1["fields"][0]["field"].as_str()), (422, Some("episode")), "{}", ck.1);
    assert!(ck.1["fields"][0]["message"].as_str().unwrap().contains("taken after episode 2"), "{}", ck.1);
    let ck = put_checkpoint(1, b"x");
    assert_eq!((ck.0, ck.1["fields"][0]["field"].as_str()), (422, Some("body")), "{}", ck.1);
    let ck = s.send("PUT", &format!("/api/leases/{lease}/checkpoint"), &lease_hdr(&token), "application/octet-stream", b"x");
    assert_eq!(ck.0, 400);
    assert_eq!(snapshot(&s), before, "refused worker calls changed the database");
    // A refused completion is the one refusal that changes something: the attempt ends, counted.
    let (st, v) = s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({}));
    assert_eq!(
        (st, v["code"].as_str(), v["episodes_stored"].as_i64(), v["trial_state"].as_str(), v["attempts"].as_i64()),
        (422, Some("incomplete_trial"), Some(1), Some("queued"), Some(1)),
        "{v}"
    );
    assert_eq!(s.post(&format!("/api/leases/{lease}/heartbeat"), &lease_hdr(&token), &json!({})).1["lease_state"], "failed");
    let (_, st) = s.get(&format!("/api/sweeps/{id}"), &[]);
    assert_eq!(st["episodes_done"], 1);
}

#[test]
fn tokens_guard_worker_and_admin_endpoints() {
    let s = TestServer::start_with(|c| {
        c.worker_token = Some("w-secret".into());
        c.admin_token = Some("a-secret".into());
    });
    let (st, v) = s.send("POST", "/api/sweeps", &[], "application/json", TINY.as_bytes());
    assert_eq!((st, v["code"].as_str()), (401, Some("unauthorized")));
    let (st, _) = s.send("POST", "/api/sweeps", &[("authorization", "Bearer w-secret")], "application/json", TINY.as_bytes());
    assert_eq!(st, 401, "the worker token is not an admin token");
    assert_eq!(s.get("/api/sweeps", &[]).1["sweeps"], json!([]), "refused creations stored nothing");
    let admin = [("authorization", "Bearer a-secret")];
    let (st, v) = s.send("POST", "/api/sweeps", &admin, "application/json", TINY.as_bytes());
    assert_eq!(st, 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(s.post("/api/leases", &[], &json!({"worker": "w", "slot": 0})).0, 401);
    assert_eq!(s.post("/api/leases", &[("authorization", "Bearer a-secret")], &json!({"worker": "w", "slot": 0})).0, 401);
    assert_eq!(s.get(&format!("/api/sweeps/{id}"), &[]).1["trials"]["running"], 0, "refused claims leased nothing");
    let worker = [("authorization", "Bearer w-secret")];
    let (lease, token, _) = s.claim(&worker, "w", 0).unwrap();
    let hb = s.post(&format!("/api/leases/{lease}/heartbeat"), &[("x-lease-token", token.as_str())], &json!({}));
    assert_eq!(hb.0, 401);
    let hb = s.post(&format!("/api/leases/{lease}/heartbeat"), &[worker[0], ("x-lease-token", token.as_str())], &json!({}));
    assert_eq!(hb.0, 200);
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &worker, &json!({})).0, 401);
    let (st, v) = s.post(&format!("/api/sweeps/{id}/cancel"), &admin, &json!({}));
    assert_eq!((st, v["state"].as_str()), (200, Some("cancelled")));
    // Reads stay open for the dashboard.
    assert_eq!(s.get("/healthz", &[]).0, 200);
}

#[test]
fn non_loopback_listen_without_tokens_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = common::config(&dir);
    c.listen = "0.0.0.0:0".parse().unwrap();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let err = rt.block_on(server::start(c.clone())).err().expect("refused");
    assert!(err.to_string().contains("non-loopback"), "{err}");
    c.worker_token = Some("w".into());
    assert!(rt.block_on(server::start(c.clone())).is_err(), "one token is not enough");
    c.admin_token = Some("a".into());
    assert!(c.check_exposure().is_ok());
}

#[test]
fn unknown_routes_and_methods_answer_json() {
    let s = TestServer::start();
    let (st, v) = s.get("/api/nothing-here", &[]);
    assert_eq!((st, v["code"].as_str()), (404, Some("no_route")));
    let (st, v) = s.send("PATCH", "/api/sweeps", &[], "application/json", b"{}");
    assert_eq!((st, v["code"].as_str()), (405, Some("method_not_allowed")));
    let (st, v) = s.get("/api/sweeps/999", &[]);
    assert_eq!((st, v["code"].as_str()), (404, Some("not_found")));
    let (st, v) = s.get("/api/sweeps/x", &[]);
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")));
    let (st, v) = s.get("/api/sweeps/1/summary?every=zero", &[]);
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")));
}

#[test]
fn dashboard_directory_is_served_at_the_root() {
    let web = tempfile::tempdir().unwrap();
    std::fs::write(web.path().join("index.html"), "<h1>dash</h1>").unwrap();
    let dir = web.path().to_path_buf();
    let s = TestServer::start_with(move |c| c.web_dir = Some(dir));
    let (st, body) = s.get_text("/", &[]);
    assert_eq!((st, body.as_str()), (200, "<h1>dash</h1>"));
    assert_eq!(s.get("/api/nope", &[]).1["code"], "no_route");
}

#[test]
fn event_stream_reports_sweep_progress_with_the_definition_only_when_it_changes() {
    let s = TestServer::start();
    let mut resp = s.agent.get(format!("{}/api/events", s.base)).call().unwrap();
    assert_eq!(resp.headers().get("content-type").unwrap().to_str().unwrap(), "text/event-stream");
    let id = create_tiny(&s);
    let mut events = BufReader::new(resp.body_mut().as_reader()).lines().map(|l| l.unwrap());
    // The next (event, data) pair the stream sends.
    let mut next = move || {
        let mut event = String::new();
        loop {
            let line = events.next().expect("the stream ended");
            if let Some(name) = line.strip_prefix("event: ") {
                event = name.to_string();
            } else if let Some(data) = line.strip_prefix("data: ") {
                return (event.clone(), data.to_string());
            }
        }
    };
    let sweep_event = |next: &mut dyn FnMut() -> (String, String), done: i64| loop {
        let (event, data) = next();
        let v: Value = serde_json::from_str(&data).unwrap();
        if event == "sweep" && v["id"] == id && v["episodes_done"] == done {
            return (v, data.len());
        }
    };
    // A new sweep's first event carries its definition.
    let (v, _) = sweep_event(&mut next, 0);
    assert_eq!(v["definition"]["name"], "tiny", "{v}");
    let (lease, token, _) = s.claim(&[], "w", 0).unwrap();
    s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({"episodes": [episode(1, 1.0, 1.0, 1.0, 1.0)]}));
    let mut saw_trial = false;
    let (v, bytes) = loop {
        let (event, data) = next();
        let v: Value = serde_json::from_str(&data).unwrap();
        saw_trial |= event == "trial" && v["state"] == "running";
        if event == "sweep" && v["id"] == id && v["episodes_done"] == 1 {
            break (v, data.len());
        }
    };
    assert!(saw_trial);
    assert_eq!(v["state"], "running");
    // Progress carries what changed: no definition, a fraction of its size.
    assert!(v.get("definition").is_none(), "{v}");
    let full = s.get(&format!("/api/sweeps/{id}"), &[]).1.to_string().len();
    assert!(bytes * 3 < full, "an update of {bytes} bytes against a status of {full}");
    // Seeds added change the definition: the next event carries it again.
    assert_eq!(s.post(&format!("/api/sweeps/{id}/seeds"), &[("x-requested-with", "t")], &json!({"seeds": 1})).0, 200);
    let (v, _) = sweep_event(&mut next, 1);
    assert_eq!(v["definition"]["seeds"].as_array().map(Vec::len), Some(3), "{v}");
    // Deleted: one `deleted` event naming it, so a dashboard drops it.
    let csrf = [("x-requested-with", "t")];
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &csrf, &json!({})).0, 200);
    assert_eq!(s.delete(&format!("/api/sweeps/{id}"), &csrf).0, 200);
    let v = loop {
        let (event, data) = next();
        if event == "deleted" {
            break serde_json::from_str::<Value>(&data).unwrap();
        }
    };
    assert_eq!(v, json!({"sweep_id": id}));
}

/// The paths and methods of api.yaml, read with a small indentation-based reader.
fn api_yaml_routes() -> BTreeSet<(String, String)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../api.yaml")).unwrap();
    let mut out = BTreeSet::new();
    let mut in_paths = false;
    let mut path = None;
    for line in text.lines() {
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        if indent == 0 {
            in_paths = line.starts_with("paths:");
            continue;
        }
        if !in_paths {
            continue;
        }
        let key = line.trim().trim_end_matches(':');
        if indent == 2 && line.trim().ends_with(':') {
            path = Some(key.trim_matches('\'').trim_matches('"').to_string());
        } else if indent == 4 && ["get:", "post:", "put:", "delete:", "patch:"].contains(&line.trim()) {
            out.insert((key.to_string(), path.clone().unwrap()));
        }
    }
    out
}

#[test]
fn api_yaml_and_router_agree_route_by_route() {
    let documented = api_yaml_routes();
    let coded: BTreeSet<(String, String)> = server::ROUTES.iter().map(|(m, p)| (m.to_string(), p.to_string())).collect();
    assert_eq!(documented, coded, "api.yaml paths+methods differ from server::ROUTES");
    // And the live router serves each of them (not the no-route fallback, not a 405).
    let s = TestServer::start();
    create_tiny(&s);
    for (method, path) in server::ROUTES {
        let concrete = path.replace("{id}", "1").replace("{name}", "waddington.svg").replace("{episode}", "1");
        if concrete == "/api/events" {
            let resp = s.agent.get(format!("{}{concrete}", s.base)).call().unwrap();
            assert_eq!(resp.status().as_u16(), 200);
            continue;
        }
        if concrete == "/api/sweeps/1/archive" {
            // Its answer is gzip, not text.
            let resp = s.agent.get(format!("{}{concrete}", s.base)).call().unwrap();
            assert_eq!(resp.status().as_u16(), 200);
            assert_eq!(resp.headers()["content-type"], "application/gzip");
            continue;
        }
        if concrete == "/api/backup" {
            // Its answer is a database file, not text.
            let resp = s.agent.post(format!("{}{concrete}", s.base)).header("content-type", "application/json").send(&b"{}"[..]).unwrap();
            assert_eq!(resp.status().as_u16(), 200);
            continue;
        }
        let (status, v) = match *method {
            "get" => s.get(&concrete, &[]),
            "post" => s.send("POST", &concrete, &[], "application/json", b"{}"),
            "put" => s.send("PUT", &concrete, &[], "application/octet-stream", b"x"),
            "delete" => s.delete(&concrete, &[("x-requested-with", "test")]),
            "patch" => s.send("PATCH", &concrete, &[("x-requested-with", "test")], "application/json", b"{}"),
            m => panic!("{m}"),
        };
        assert_ne!(v["code"], "no_route", "{method} {path} is not routed");
        assert_ne!(status, 405, "{method} {path} is not routed for its method");
    }
}

#[test]
fn checkpoints_have_their_own_size_limit() {
    let s = TestServer::start_with(|c| {
        c.max_body_bytes = 64 << 10;
        c.max_checkpoint_bytes = 256 << 10;
    });
    create_tiny(&s);
    let (lease, token, _) = s.claim(&[], "w", 0).unwrap();
    let rows: Vec<Value> = (1..=3).map(|e| episode(e, 1.0, 1.0, 1.0, 1.0)).collect();
    assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({"episodes": rows})).0, 200);
    let path = format!("/api/leases/{lease}/checkpoint?episode=3");
    let big = common::checkpoint(3, &vec![7u8; 200 << 10]);
    let (st, v) = s.send("PUT", &path, &lease_hdr(&token), "application/octet-stream", &big);
    assert_eq!((st, v["bytes"].as_u64()), (200, Some(big.len() as u64)), "a checkpoint above the JSON limit is accepted: {v}");
    let too_big = vec![7u8; 300 << 10];
    let (st, v) = s.send("PUT", &path, &lease_hdr(&token), "application/octet-stream", &too_big);
    assert_eq!((st, v["code"].as_str()), (413, Some("payload_too_large")), "{v}");
    let (_, bytes, episode) = s.get_bytes(&format!("/api/leases/{lease}/checkpoint"), &lease_hdr(&token));
    assert_eq!((bytes.len(), episode.as_deref()), (big.len(), Some("3")), "the refused upload left the stored checkpoint alone");
}

#[test]
fn summary_interval_out_of_range_is_refused_naming_every() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    for every in ["0", "100001"] {
        let (st, v) = s.get(&format!("/api/sweeps/{id}/summary?every={every}"), &[]);
        assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("every")), "{v}");
    }
    // Longer than the trial (6): the last episode only, as api.yaml says.
    for every in ["6", "7", "100000"] {
        let (st, v) = s.get(&format!("/api/sweeps/{id}/summary?every={every}"), &[]);
        assert_eq!((st, v["checkpoints"].clone()), (200, json!([6])), "every={every}");
    }
    let (st, v) = s.get(&format!("/api/sweeps/{id}/summary?every=6"), &[]);
    assert_eq!((st, v["checkpoints"].clone()), (200, json!([6])));
    // JSON's 3.0 is an integer, as api.yaml's schemas read it.
    let (st, claimed) = s.post("/api/leases", &[], &json!({"worker": "w", "slot": 3.0}));
    assert_eq!(st, 201, "{claimed}");
    // No episodes yet: groups exist, with no points.
    assert!(v["groups"].as_array().unwrap().iter().all(|g| g["points"] == json!([])));
}

/// Variants cross the other factors: 2 variants × 2 curricula × 2 seeds = 8 trials, each
/// carrying its own world and learner; the CSV names the variant, the summary groups by it,
/// the figures draw one variant at a time.
#[test]
fn sweep_variants_cross_the_factors_and_group_csv_summary_and_figures() {
    let s = TestServer::start();
    let def = json!({"name": "ablation", "curricula": ["C1", "C2"], "tactile": ["none"], "objects": ["O1"], "seeds": 2,
        "episodes": 2, "steps_per_episode": 20, "profile": "lift",
        "variants": [{"name": "light", "world": {"link_mass_kg": 0.034}}, {"name": "heavy"}, ]});
    let (status, v) = s.post("/api/sweeps", &[], &def);
    assert_eq!((status, v["trials"].as_i64()), (201, Some(8)), "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(v["definition"]["variants"][0]["world"]["link_mass_kg"], 0.034);
    assert_eq!(v["definition"]["variants"][1]["world"]["link_mass_kg"], 0.068, "the lift profile's links");
    assert_eq!(v["definition"]["variants"][1]["ppo"]["learning_rate"], 0.0003);
    while let Some((lease, token, grant)) = s.claim(&[], "w", 0) {
        let variant = grant["spec"]["variant"].as_str().unwrap().to_string();
        let mass = grant["spec"]["world"]["link_mass_kg"].as_f64().unwrap();
        assert_eq!(mass, if variant == "light" { 0.034 } else { 0.068 }, "{grant}");
        assert_eq!(grant["spec"]["profile"], "lift");
        let lift = if variant == "heavy" { 20.0 } else { 1.0 };
        let rows: Vec<Value> = (1..=2).map(|e| episode(e, lift, lift, 0.5, -100.0)).collect();
        let (st, r) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({ "episodes": rows }));
        assert_eq!(st, 200, "{r}");
        let (st, end) = s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({}));
        assert_eq!(st, 200, "{end}");
    }
    let (_, trial) = s.get("/api/trials/1", &[]);
    assert_eq!(trial["variant"], "light", "{trial}");
    assert_eq!(trial["spec"]["world"]["link_mass_kg"], 0.034);

    let (_, csv) = s.get_text(&format!("/api/sweeps/{id}/episodes.csv"), &[]);
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("trial_id,curriculum,tactile,object,seed,episode,lr_schedule,variant,"), "{}", lines[0]);
    assert_eq!(lines.len(), 1 + 8 * 2);
    assert_eq!(lines.iter().filter(|l| l.split(',').nth(7) == Some("heavy")).count(), 8);

    let (_, sum) = s.get(&format!("/api/sweeps/{id}/summary"), &[]);
    let groups = sum["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 4, "variant × curriculum: {sum}");
    let heavy_c1 = groups.iter().find(|g| g["variant"] == "heavy" && g["curriculum"] == "C1").unwrap();
    assert_eq!(heavy_c1["points"].as_array().unwrap().last().unwrap()["mean_lift_mm"]["mean"], 20.0);
    assert!(sum["anova"].as_array().unwrap().iter().any(|a| a["variant"] == "light"));

    let (st, light) = s.get_text(&format!("/api/sweeps/{id}/figures/waddington.svg"), &[]);
    assert_eq!(st, 200);
    assert!(light.contains("variant light"), "the first variant is drawn by default");
    let (st, heavy) = s.get_text(&format!("/api/sweeps/{id}/figures/waddington.svg?variant=heavy"), &[]);
    assert_eq!(st, 200);
    assert!(heavy.contains("variant heavy") && heavy != light);
    let (st, e) = s.get(&format!("/api/sweeps/{id}/figures/waddington.svg?variant=nope"), &[]);
    assert_eq!((st, e["fields"][0]["field"].as_str()), (422, Some("variant")), "{e}");
}

/// A bad world or PPO key or value is a 422 naming it, under the variant when it is the
/// variant's, and stores nothing.
#[test]
fn bad_world_and_ppo_overrides_are_named_and_store_nothing() {
    let s = TestServer::start();
    let base = json!({"name": "x", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 2});
    let with = |extra: Value| {
        let mut d = base.clone();
        d.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        d
    };
    for (extra, field) in [
        (json!({"world": {"link_mass": 0.1}}), "world.link_mass"),
        (json!({"world": {"link_mass_kg": "heavy"}}), "world.link_mass_kg"),
        (json!({"world": {"link_mass_kg": -1.0}}), "world.link_mass_kg"),
        (json!({"world": {"substeps": 0}}), "world.substeps"),
        (json!({"ppo": {"lr": 1e-3}}), "ppo.lr"),
        (json!({"profile": "mine"}), "profile"),
        (json!({"variants": [{"name": "a", "world": {"gravity": 1}}]}), "variants[0].world.gravity"),
        (json!({"variants": [{"name": "a"}, {"name": "a"}]}), "variants[1].name"),
        (json!({"variants": [{"name": "=cmd()"}]}), "variants[0].name"),
    ] {
        let (status, v) = s.post("/api/sweeps", &[], &with(extra.clone()));
        assert_eq!(status, 422, "{extra}: {v}");
        let fields: Vec<&str> = v["fields"].as_array().unwrap().iter().map(|f| f["field"].as_str().unwrap()).collect();
        assert!(fields.contains(&field), "{extra}: expected {field} in {fields:?}");
    }
    let (_, list) = s.get("/api/sweeps", &[]);
    assert_eq!(list["sweeps"].as_array().map(Vec::len), Some(0), "nothing stored: {list}");
}

/// Metrics go worker → JSON → coordinator → SQLite → JSON bit for bit: determinism is only
/// worth something if the stored numbers are the computed ones (a parser that rounds the last
/// digit breaks "same spec and seed, same metrics").
#[test]
fn episode_metrics_are_stored_and_served_bit_for_bit() {
    let s = TestServer::start();
    let _ = create_tiny(&s);
    let (lease, token, grant) = s.claim(&[], "w", 0).unwrap();
    let n = grant["spec"]["episodes"].as_u64().unwrap() as u32;
    // Full-precision doubles of the kind a trial computes (sums of many terms).
    let value = |e: u32, k: u32| -1170.0 - (e as f64 * 0.123_456_789_012_345_6 + k as f64 / 7.0).sin() * 97.3 / 3.0;
    let rows: Vec<Value> = (1..=n)
        .map(|e| {
            let mut r = episode(e, value(e, 1), 50.0, value(e, 2) / 1000.0, value(e, 3));
            r["reward_lift"] = json!(value(e, 3) - 12.5);
            r["entropy"] = json!(value(e, 4) / 100.0);
            r
        })
        .collect();
    let (st, r) = s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({ "episodes": rows }));
    assert_eq!(st, 200, "{r}");
    let (_, back) = s.get(&format!("/api/trials/{}/episodes", grant["trial"]["id"]), &[]);
    let back = back["episodes"].as_array().unwrap();
    assert_eq!(back.len(), n as usize);
    for (sent, got) in rows.iter().zip(back) {
        for key in ["mean_lift_mm", "rotations", "cumulative_reward", "reward_lift", "entropy"] {
            assert_eq!(sent[key].as_f64().unwrap().to_bits(), got[key].as_f64().unwrap().to_bits(), "{key}: sent {} got {}", sent[key], got[key]);
        }
    }
}

/// A well-formed replay of `episode` of the tiny sweep's trials (50 steps, a frame every 4th
/// step and the last: 13 frames).
fn tiny_replay(episode: u32) -> experiment::replay::Replay {
    use experiment::replay::*;
    let frames = (0..13).map(|k| (0..REPLAY_COLUMNS.len()).map(|c| (k * 100 + c) as f32 * 1e-4).collect()).collect();
    Replay {
        episode,
        eval_seed: EVAL_SEED,
        steps: 50,
        control_dt_s: 0.01,
        every: 4,
        lift_success_pct: 12.5,
        rotations: 0.25,
        mean_lift_mm: 3.0,
        geometry: ReplayGeometry {
            palm_radius_m: 0.06,
            palm_thickness_m: 0.002,
            link_length_m: 0.05,
            link_radius_m: 0.005,
            pad_start_m: 0.03,
            finger_bases_m: [[-0.04, 0.0], [-0.04, 0.0], [0.04, 0.0]],
            closing_sign: [-1.0, -1.0, 1.0],
            ball_radius_m: 0.035,
            lift_band_z_m: [0.056, 0.064],
        },
        columns: REPLAY_COLUMNS.iter().map(|c| c.to_string()).collect(),
        frames,
    }
}

/// The smallest safetensors file: one f32 tensor.
fn tiny_safetensors() -> Vec<u8> {
    let header = br#"{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}}"#;
    let mut b = (header.len() as u64).to_le_bytes().to_vec();
    b.extend_from_slice(header);
    b.extend_from_slice(&1.0f32.to_le_bytes());
    b
}

#[test]
fn replays_are_uploaded_on_the_lease_idempotently_listed_and_served_with_the_final_policy() {
    let s = TestServer::start();
    create_tiny(&s);
    let (lease, token, grant) = s.claim(&[], "w", 0).unwrap();
    let trial = grant["trial"]["id"].as_i64().unwrap();
    let put = |episode: u32, body: &experiment::replay::Replay| {
        s.send("PUT", &format!("/api/leases/{lease}/replays/{episode}"), &lease_hdr(&token), "application/json", &serde_json::to_vec(body).unwrap())
    };
    let (st, v) = s.get(&format!("/api/trials/{trial}/replays"), &[]);
    assert_eq!((st, v["replays"].as_array().map(Vec::len)), (200, Some(0)), "{v}");

    for ep in [3, 6, 6] {
        let (st, v) = put(ep, &tiny_replay(ep));
        assert_eq!((st, v["frames"].as_u64()), (200, Some(13)), "{v}");
    }
    let (_, v) = s.get(&format!("/api/trials/{trial}/replays"), &[]);
    assert_eq!(
        v["replays"].as_array().unwrap().iter().map(|r| r["episode"].as_u64().unwrap()).collect::<Vec<_>>(),
        [3, 6],
        "re-sent replay stored once: {v}"
    );
    assert_eq!(
        (v["replays"][1]["lift_success_pct"].as_f64(), v["replays"][1]["rotations"].as_f64(), v["replays"][1]["has_policy"].as_bool()),
        (Some(12.5), Some(0.25), Some(false))
    );
    let (st, got) = s.get(&format!("/api/trials/{trial}/replays/6"), &[]);
    assert_eq!(st, 200);
    assert_eq!(serde_json::from_value::<experiment::replay::Replay>(got).unwrap(), tiny_replay(6));

    // Refusals, each JSON naming the problem.
    let (st, v) = put(5, &tiny_replay(6));
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("episode")), "{v}");
    let mut short = tiny_replay(4);
    short.frames[2].pop();
    let (st, v) = put(4, &short);
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("frames[2]")), "{v}");
    let (st, v) = put(7, &tiny_replay(7));
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("episode")), "beyond the trial's 6 episodes: {v}");
    let (st, v) = s.send("PUT", &format!("/api/leases/{lease}/replays/4"), &lease_hdr(&token), "text/plain", b"{}");
    assert_eq!((st, v["code"].as_str()), (415, Some("unsupported_media_type")));
    let (st, v) = s.send("PUT", &format!("/api/leases/{lease}/replays/4"), &[], "application/json", &serde_json::to_vec(&tiny_replay(4)).unwrap());
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")), "no lease token: {v}");
    let (st, v) = s.send(
        "PUT",
        &format!("/api/leases/{lease}/replays/4"),
        &lease_hdr("wrong"),
        "application/json",
        &serde_json::to_vec(&tiny_replay(4)).unwrap(),
    );
    assert_eq!((st, v["code"].as_str()), (409, Some("lease_not_current")), "{v}");

    // The policy goes with a stored replay, and must be a safetensors file.
    let policy = |episode: u32, bytes: &[u8]| {
        s.send("PUT", &format!("/api/leases/{lease}/replays/{episode}/policy"), &lease_hdr(&token), "application/octet-stream", bytes)
    };
    let (st, v) = policy(5, &tiny_safetensors());
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("episode")), "episode 5 is not the trial's last: {v}");
    let (st, v) = policy(6, b"\x00\x01weights");
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("body")), "{v}");
    // Only with the trial's last replay; only a file that names this trial, if it names one;
    // a header too large for a policy is refused unread.
    let (st, v) = policy(3, &tiny_safetensors());
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("episode")), "episode 3 is not the trial's last: {v}");
    let named = |spec: &Value| {
        let header =
            json!({"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}, "__metadata__": {"trial_spec": spec.to_string()}}).to_string();
        let mut b = (header.len() as u64).to_le_bytes().to_vec();
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(&1.0f32.to_le_bytes());
        b
    };
    let mut other = grant["spec"].clone();
    other["seed"] = json!(other["seed"].as_u64().unwrap() + 1);
    let (st, v) = policy(6, &named(&other));
    assert_eq!((st, v["fields"][0]["field"].as_str()), (422, Some("body")), "another trial's policy: {v}");
    assert!(v["fields"][0]["message"].as_str().unwrap().contains("another trial's"), "{v}");
    let mut huge = (2u64 << 20).to_le_bytes().to_vec();
    huge.resize(8 + (2 << 20) + 4, b' ');
    let (st, v) = policy(6, &huge);
    assert!(st == 422 && v["fields"][0]["message"].as_str().unwrap().contains("at most"), "{v}");
    let (st, v) = s.get(&format!("/api/trials/{trial}/policy.safetensors"), &[]);
    assert_eq!((st, v["code"].as_str()), (404, Some("not_found")), "no policy yet: {v}");
    for _ in 0..2 {
        let (st, v) = policy(6, &tiny_safetensors());
        assert_eq!(st, 200, "{v}");
    }
    // Re-sending the replay keeps its policy.
    assert_eq!(put(6, &tiny_replay(6)).0, 200);
    let (st, bytes, _) = s.get_bytes(&format!("/api/trials/{trial}/policy.safetensors"), &[]);
    assert_eq!((st, bytes), (200, tiny_safetensors()));
    let (_, v) = s.get(&format!("/api/trials/{trial}/replays"), &[]);
    assert_eq!(v["replays"][1]["has_policy"], true);
    let (st, v) = policy(6, &named(&grant["spec"]));
    assert_eq!(st, 200, "a policy that names this trial: {v}");

    // A spent lease can upload nothing more; unknown trials and episodes are 404s.
    let _ = s.post(&format!("/api/leases/{lease}/release"), &lease_hdr(&token), &json!({}));
    let (st, v) = put(3, &tiny_replay(3));
    assert_eq!((st, v["code"].as_str()), (409, Some("lease_not_current")), "{v}");
    for path in ["/api/trials/99/replays", "/api/trials/99/replays/1", "/api/trials/99/policy.safetensors", "/api/trials/1/replays/5"] {
        let path = path.replace("/trials/1/", &format!("/trials/{trial}/"));
        let (st, v) = s.get(&path, &[]);
        assert_eq!((st, v["code"].as_str()), (404, Some("not_found")), "{path}: {v}");
    }
    let (st, v) = s.get(&format!("/api/trials/{trial}/replays/x"), &[]);
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")), "{v}");
}

/// One raw HTTP/1.1 request, so the test controls every header (Host included).
fn raw(addr: &str, request: &str) -> String {
    use std::io::{Read, Write};
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.write_all(request.as_bytes()).unwrap();
    let mut out = String::new();
    let _ = c.read_to_string(&mut out);
    out
}

fn status_of(response: &str) -> u16 {
    response.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0)
}

/// Without tokens the coordinator listens on loopback only, and answers only requests naming
/// this machine (DNS rebinding) from local pages; cancelling needs JSON or a custom header,
/// so a cross-site form cannot do it.
#[test]
fn without_tokens_foreign_hosts_origins_and_cross_site_posts_are_refused() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let addr = s.base.trim_start_matches("http://").to_string();
    let get =
        |host: &str, extra: &str| status_of(&raw(&addr, &format!("GET /api/sweeps HTTP/1.1\r\nHost: {host}\r\n{extra}Connection: close\r\n\r\n")));
    assert_eq!(get(&addr, ""), 200);
    assert_eq!(get("localhost:8080", ""), 200);
    assert_eq!(get("evil.example:8080", ""), 403);
    assert_eq!(get(&addr, "Origin: http://evil.example\r\n"), 403);
    assert_eq!(get(&addr, "Origin: http://localhost:5173\r\n"), 200);
    // A bracketed loopback address with a foreign name glued on, and a second Host after a
    // loopback one (hardening round four).
    assert_eq!(get("[::1]evil.example", ""), 403);
    assert_eq!(get("[::1]:8080", ""), 200);
    assert_eq!(get(&addr, "Host: evil.example\r\n"), 403);
    let r = raw(&addr, "GET /api/sweeps HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n");
    assert!(r.contains("\"forbidden\""), "{r}");
    // An absolute-form request line names the host as well as Host does.
    let absolute = |target: &str| status_of(&raw(&addr, &format!("GET {target} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n")));
    assert_eq!(absolute("http://evil.example/api/sweeps"), 403);
    assert_eq!(absolute(&format!("http://{addr}/api/sweeps")), 200);

    let cancel = format!("/api/sweeps/{id}/cancel");
    let (st, v) = s.send("POST", &cancel, &[], "application/x-www-form-urlencoded", b"a=1");
    assert_eq!((st, v["code"].as_str()), (403, Some("forbidden")), "{v}");
    assert_eq!(s.send("POST", &cancel, &[("X-Requested-With", "waddington")], "text/plain", b"").0, 200);
}

/// With both tokens, writes from any Host reach the bearer check (a proxy in front); reads
/// need no token, so on loopback they keep the Host check (DNS rebinding).
#[test]
fn with_both_tokens_the_bearer_decides_writes_and_loopback_reads_keep_the_host_check() {
    let s = TestServer::start_with(|c| {
        c.worker_token = Some("w-secret".into());
        c.admin_token = Some("a-secret".into());
    });
    let addr = s.base.trim_start_matches("http://").to_string();
    let r = raw(&addr, "GET /api/sweeps HTTP/1.1\r\nHost: coordinator.lab.example\r\nConnection: close\r\n\r\n");
    assert_eq!(status_of(&r), 403, "a rebinding page on a loopback coordinator reads nothing: {r}");
    let r = raw(&addr, &format!("GET /api/sweeps HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"));
    assert_eq!(status_of(&r), 200, "{r}");
    let r = raw(&addr, "POST /api/leases HTTP/1.1\r\nHost: coordinator.lab.example\r\nContent-Type: application/json\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{}");
    assert_eq!(status_of(&r), 401, "{r}");
}

#[test]
fn with_a_read_token_every_api_read_but_the_workers_needs_it_as_bearer_or_cookie() {
    let s = TestServer::start_with(|c| {
        c.worker_token = Some("w-secret".into());
        c.admin_token = Some("a-secret".into());
        c.read_token = Some("r-secret".into());
    });
    let admin = [("Authorization", "Bearer a-secret")];
    let (st, v) =
        s.post("/api/sweeps", &admin, &json!({"name": "r", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 2}));
    assert_eq!(st, 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    let sweep = format!("/api/sweeps/{id}");
    let (st, v) = s.get(&sweep, &[]);
    assert_eq!((st, v["code"].as_str()), (401, Some("unauthorized")), "{v}");
    for path in ["/api/sweeps", "/api/vocabulary", "/api/events", &format!("{sweep}/episodes.csv"), &format!("{sweep}/figures/joint.svg")] {
        assert_eq!(s.get_text(path, &[]).0, 401, "{path}");
    }
    assert_eq!(s.get(&sweep, &[("Authorization", "Bearer r-secret")]).0, 200);
    assert_eq!(s.get(&sweep, &[("Authorization", "bearer a-secret")]).0, 200, "the admin token reads too");
    assert_eq!(s.get(&sweep, &[("Cookie", "theme=dark; waddington_read=r-secret")]).0, 200, "the dashboard's cookie");
    assert_eq!(s.get(&sweep, &[("Authorization", "Bearer w-secret")]).0, 401, "the worker token is not a read token");
    assert_eq!(s.get(&sweep, &[("Cookie", "waddington_read=wrong")]).0, 401);
    assert_eq!(s.get("/healthz", &[]).0, 200);
    // The workers' calls are the worker token's business, not the read token's.
    let (st, v) = s.get("/api/leases/1/checkpoint", &[("Authorization", "Bearer w-secret"), ("X-Lease-Token", "x")]);
    assert_ne!(st, 401, "{v}");
}

#[test]
fn event_streams_beyond_the_cap_are_answered_busy() {
    let s = TestServer::start_with(|c| c.max_event_subscribers = 1);
    let addr = s.base.trim_start_matches("http://").to_string();
    use std::io::{Read, Write};
    let mut first = std::net::TcpStream::connect(&addr).unwrap();
    first.write_all(format!("GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()).unwrap();
    let mut head = [0u8; 12];
    first.read_exact(&mut head).unwrap();
    assert_eq!(&head, b"HTTP/1.1 200");
    let (st, v) = s.get("/api/events", &[]);
    assert_eq!((st, v["code"].as_str()), (503, Some("busy")), "{v}");
    drop(first);
    // The slot frees when the first stream closes.
    let mut freed = false;
    for _ in 0..50 {
        let mut again = std::net::TcpStream::connect(&addr).unwrap();
        again.write_all(format!("GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()).unwrap();
        again.read_exact(&mut head).unwrap();
        if &head == b"HTTP/1.1 200" {
            freed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(freed, "the closed stream's slot was never freed");
}

#[test]
fn one_client_cannot_hold_every_event_stream() {
    let s = TestServer::start_with(|c| c.max_event_streams_per_client = 2);
    let addr = s.base.trim_start_matches("http://").to_string();
    use std::io::{Read, Write};
    let open = || {
        let mut c = std::net::TcpStream::connect(&addr).unwrap();
        c.write_all(format!("GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()).unwrap();
        let mut head = [0u8; 12];
        c.read_exact(&mut head).unwrap();
        (c, head)
    };
    let (first, h1) = open();
    let (_second, h2) = open();
    assert_eq!((&h1, &h2), (b"HTTP/1.1 200", b"HTTP/1.1 200"));
    let (st, v) = s.get("/api/events", &[]);
    assert_eq!((st, v["code"].as_str()), (429, Some("too_many_streams")), "{v}");
    drop(first);
    let mut freed = false;
    for _ in 0..50 {
        if open().1 == *b"HTTP/1.1 200" {
            freed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(freed, "the closed stream's slot was never given back to its client");
}

#[test]
fn a_client_that_never_finishes_its_headers_is_disconnected() {
    let s = TestServer::start_with(|c| c.header_read_timeout = Duration::from_millis(300));
    let addr = s.base.trim_start_matches("http://").to_string();
    use std::io::{Read, Write};
    let mut c = std::net::TcpStream::connect(&addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    c.write_all(b"GET /api/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\n").unwrap();
    let started = std::time::Instant::now();
    let mut buf = Vec::new();
    let _ = c.read_to_end(&mut buf);
    assert!(started.elapsed() < Duration::from_secs(3), "still connected after {:?}", started.elapsed());
}

#[test]
fn event_streams_end_after_their_maximum_age() {
    let s = TestServer::start_with(|c| c.event_stream_max = Duration::from_millis(300));
    let started = std::time::Instant::now();
    let (st, _) = s.get_text("/api/events", &[]);
    assert_eq!(st, 200);
    assert!(started.elapsed() < Duration::from_secs(5), "the stream lasted {:?}", started.elapsed());
}

#[test]
fn a_panicking_handler_is_answered_with_a_json_500_and_the_server_keeps_serving() {
    use axum::routing::get;
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    let addr = rt.block_on(async {
        let app: axum::Router = server::catch_panics(
            axum::Router::new().route("/boom", get(|| async { panic!("a bug") as &'static str })).route("/fine", get(|| async { "fine" })),
        );
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        tokio::spawn(async move { axum::serve(listener, app).await });
        addr
    });
    let agent = ureq::Agent::new_with_config(ureq::Agent::config_builder().http_status_as_error(false).build());
    let mut resp = agent.get(&format!("http://{addr}/boom")).call().expect("an answer, not a closed connection");
    assert_eq!(resp.status().as_u16(), 500);
    let body: serde_json::Value = serde_json::from_str(&resp.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!(body["code"], "internal", "{body}");
    assert!(!body["message"].as_str().unwrap().contains("a bug"), "the panic's text is logged, not sent: {body}");
    let mut fine = agent.get(&format!("http://{addr}/fine")).call().unwrap();
    assert_eq!(fine.body_mut().read_to_string().unwrap(), "fine");
}

#[test]
fn a_claim_from_another_protocol_version_is_refused_naming_both_versions() {
    use experiment::protocol::{PROTOCOL_HEADER, PROTOCOL_VERSION};
    let s = TestServer::start();
    create_tiny(&s);
    let (st, health) = s.get("/healthz", &[]);
    assert_eq!((st, health["protocol"].as_u64()), (200, Some(PROTOCOL_VERSION as u64)), "{health}");
    let claim = json!({"worker": "w", "slot": 0});
    let newer = (PROTOCOL_VERSION + 1).to_string();
    for (header, worker) in [(Some(newer.as_str()), PROTOCOL_VERSION + 1), (Some("1"), 1), (None, 1)] {
        let (st, v) = match header {
            Some(h) => s.post("/api/leases", &[(PROTOCOL_HEADER, h)], &claim),
            // A worker from before versions sends no header at all.
            None => {
                let mut resp =
                    s.agent.post(format!("{}/api/leases", s.base)).header("content-type", "application/json").send(claim.to_string()).unwrap();
                (resp.status().as_u16(), serde_json::from_str(&resp.body_mut().read_to_string().unwrap()).unwrap())
            }
        };
        assert_eq!((st, v["code"].as_str()), (409, Some("protocol_mismatch")), "{header:?}: {v}");
        assert_eq!((v["worker_protocol"].as_u64(), v["coordinator_protocol"].as_u64()), (Some(worker as u64), Some(PROTOCOL_VERSION as u64)), "{v}");
        assert!(v["message"].as_str().unwrap().contains(&PROTOCOL_VERSION.to_string()), "{v}");
    }
    assert_eq!(s.post("/api/leases", &[(PROTOCOL_HEADER, "two")], &claim).1["code"], "bad_request");
    let (_, trials) = s.get("/api/sweeps/1/trials", &[]);
    assert!(trials["trials"].as_array().unwrap().iter().all(|t| t["state"] == "queued"), "a refused claim leased something: {trials}");
    assert!(s.claim(&[], "w", 0).is_some(), "this build's version is leased to");
}

#[test]
fn an_adaptive_trial_is_leased_only_to_workers_that_speak_its_protocol() {
    use experiment::protocol::{PROTOCOL_HEADER, PROTOCOL_VERSION};
    let s = TestServer::start();
    // One fixed and one adaptive curriculum (its first phase may end on a criterion, which a
    // protocol-2 build would ignore and run at full length).
    let (st, v) = s.post(
        "/api/sweeps",
        &[],
        &json!({"name": "mixed fleet", "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 20,
                "curricula": ["C1", {"id": "C1-hold", "phases": [
                    {"episodes": 2, "c_r": 0.0, "c_l": 0.49, "until": {"metric": "lift_success_pct", "window": 1, "at_least": 85.0}},
                    {"episodes": 2, "c_r": 0.51, "c_l": 0.49}]}]}),
    );
    assert_eq!(st, 201, "{v}");
    let old = [(PROTOCOL_HEADER, "2")];
    let (_, _, fixed) = s.claim(&old, "old", 0).expect("a protocol-2 worker runs the fixed curriculum");
    assert_eq!(fixed["spec"]["curriculum"]["id"], "C1");
    assert!(s.claim(&old, "old", 1).is_none(), "the adaptive trial is not offered to protocol 2");
    let current = PROTOCOL_VERSION.to_string();
    let (_, _, adaptive) = s.claim(&[(PROTOCOL_HEADER, current.as_str())], "new", 0).expect("this build's worker gets it");
    assert_eq!(adaptive["spec"]["curriculum"]["id"], "C1-hold");
}

#[test]
fn a_trial_every_worker_refuses_goes_to_the_others_then_fails_with_every_reason() {
    let s = TestServer::start();
    create_tiny(&s);
    let refuse = |lease: i64, token: &str, reason: &str| {
        let (st, v) = s.post(&format!("/api/leases/{lease}/refuse"), &lease_hdr(token), &json!({"reason": reason}));
        assert_eq!(st, 200, "{v}");
        v
    };
    let (lease, token, first) = s.claim(&[], "old-a", 0).unwrap();
    let trial = first["trial"]["id"].as_i64().unwrap();
    let v = refuse(lease, &token, "unknown field `future` in world");
    assert_eq!((v["trial_state"].as_str(), v["attempts"].as_i64()), (Some("queued"), Some(1)), "{v}");
    // The refusing worker is handed the next trial, never this one again; the others get it.
    let (lease_a2, token_a2, again) = s.claim(&[], "old-a", 0).unwrap();
    assert_ne!(again["trial"]["id"].as_i64(), Some(trial), "a refused trial went back to the worker that refused it");
    assert_eq!(s.post(&format!("/api/leases/{lease_a2}/release"), &lease_hdr(&token_a2), &json!({})).0, 200);
    let (lease, token, to_b) = s.claim(&[], "old-b", 0).unwrap();
    assert_eq!(to_b["trial"]["id"].as_i64(), Some(trial));
    refuse(lease, &token, "unknown field `future` in world");
    let (lease, token, to_c) = s.claim(&[], "old-c", 0).unwrap();
    assert_eq!(to_c["trial"]["id"].as_i64(), Some(trial));
    let v = refuse(lease, &token, "invalid spec: steps_per_episode\u{1b}[31m\r\u{0}forged\nsecond line");
    assert_eq!((v["trial_state"].as_str(), v["attempts"].as_i64()), (Some("failed"), Some(3)), "{v}");
    let (_, t) = s.get(&format!("/api/trials/{trial}"), &[]);
    let reason = t["fail_reason"].as_str().unwrap_or_default();
    for part in ["failed after 3 attempts", "old-a: refused: unknown field", "old-b: refused", "old-c: refused: invalid spec"] {
        assert!(reason.contains(part), "{part:?} not in {reason:?}");
    }
    // Control characters but newline and tab reach neither the log nor the stored reason.
    assert!(reason.contains("\u{FFFD}[31m\u{FFFD}\u{FFFD}forged\nsecond line"), "{reason:?}");
}

#[test]
fn pruning_deletes_only_done_trials_checkpoints() {
    let s = TestServer::start();
    let id = create_tiny(&s);
    let checkpoint = |lease: i64, token: &str, episode: u32| {
        let path = format!("/api/leases/{lease}/checkpoint?episode={episode}");
        let (st, v) = s.send("PUT", &path, &lease_hdr(token), "application/octet-stream", &common::checkpoint(episode, &[7u8; 1000]));
        assert_eq!((st, v["stored"].as_bool()), (200, Some(true)), "{v}");
    };
    // One trial runs to the end with a checkpoint; another is running with one.
    let (done, done_token, grant) = s.claim(&[], "w", 0).unwrap();
    let rows: Vec<Value> = (1..=6).map(|e| episode(e, 1.0, 1.0, 1.0, 1.0)).collect();
    assert_eq!(s.post(&format!("/api/leases/{done}/episodes"), &lease_hdr(&done_token), &json!({"episodes": rows})).0, 200);
    checkpoint(done, &done_token, 6);
    assert_eq!(s.post(&format!("/api/leases/{done}/complete"), &lease_hdr(&done_token), &json!({})).0, 200);
    let (running, running_token, _) = s.claim(&[], "w", 1).unwrap();
    assert_eq!(
        s.post(&format!("/api/leases/{running}/episodes"), &lease_hdr(&running_token), &json!({"episodes": [episode(1, 1.0, 1.0, 1.0, 1.0)]})).0,
        200
    );
    checkpoint(running, &running_token, 1);

    let (st, v) = s.post(&format!("/api/sweeps/{id}/prune"), &[], &json!({}));
    assert_eq!(
        (st, v["checkpoints_deleted"].as_u64(), v["bytes_freed"].as_u64()),
        (200, Some(1), Some(common::checkpoint(6, &[7u8; 1000]).len() as u64)),
        "{v}"
    );
    assert_eq!(s.post(&format!("/api/sweeps/{id}/prune"), &[], &json!({})).1["checkpoints_deleted"], 0, "pruning twice deletes nothing more");
    let (_, trial) = s.get(&format!("/api/trials/{}", grant["trial"]["id"]), &[]);
    assert_eq!(trial["checkpoint_episode"], Value::Null, "{trial}");
    let (st, ck, _) = s.get_bytes(&format!("/api/leases/{running}/checkpoint"), &lease_hdr(&running_token));
    assert_eq!((st, ck.len()), (200, common::checkpoint(1, &[7u8; 1000]).len()), "the running trial's checkpoint is kept");
    // Cancelled, the running trial keeps its checkpoint too: resume goes on from it.
    assert_eq!(s.post(&format!("/api/sweeps/{id}/cancel"), &[("x-requested-with", "t")], &json!({})).0, 200);
    assert_eq!(s.post(&format!("/api/sweeps/{id}/prune"), &[], &json!({})).1["checkpoints_deleted"], 0, "a cancelled trial's checkpoint is kept");
    assert_eq!(s.post(&format!("/api/sweeps/{id}/resume"), &[("x-requested-with", "t")], &json!({})).0, 200);
    let (_, _, again) = s.claim(&[], "w", 2).unwrap();
    assert_eq!(again["checkpoint"]["episode"].as_u64(), Some(1), "resumed from its checkpoint: {again}");
    assert_eq!(s.post("/api/sweeps/999/prune", &[], &json!({})).0, 404);
}

#[test]
fn hostile_bodies_paths_and_auth_spellings_get_the_right_answers() {
    let web = tempfile::tempdir().unwrap();
    std::fs::write(web.path().join("index.html"), "<html></html>").unwrap();
    let dir = web.path().to_path_buf();
    let s = TestServer::start_with(|c| {
        c.web_dir = Some(dir);
        c.admin_token = Some("a-secret".into());
    });
    // A body with data after its JSON value, and an object with a key twice: 400, nothing stored.
    let body = format!("{}GARBAGE", TINY);
    let (st, v) = s.send("POST", "/api/sweeps", &[("authorization", "Bearer a-secret")], "application/json", body.as_bytes());
    assert_eq!((st, v["code"].as_str()), (400, Some("malformed_json")), "{v}");
    let twice = r#"{"name": "dup", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 2, "ppo": {"ent_coef": 0.1, "ent_coef": 0.0}}"#;
    let (st, v) = s.send("POST", "/api/sweeps", &[("authorization", "Bearer a-secret")], "application/json", twice.as_bytes());
    assert_eq!((st, v["code"].as_str()), (400, Some("malformed_json")), "{v}");
    assert!(v["message"].as_str().unwrap().contains("duplicate key"), "{v}");
    assert_eq!(s.get("/api/sweeps", &[]).1["sweeps"], json!([]), "a refused body stored something");
    // The auth scheme's name in any case.
    let (st, v) = s.send("POST", "/api/sweeps", &[("authorization", "bearer a-secret")], "application/json", TINY.as_bytes());
    assert_eq!(st, 201, "{v}");
    // A path segment too long for the file system is a JSON 404, not a 500.
    let long = format!("/{}", "a".repeat(300));
    let (st, v) = s.get(&long, &[]);
    assert_eq!((st, v["code"].as_str()), (404, Some("no_route")), "{v}");
    assert_eq!(s.get_text("/", &[]).0, 200, "the dashboard is still served");
}

#[test]
fn two_stalled_csv_downloads_leave_summaries_answering() {
    use std::io::Write;
    let s = TestServer::start();
    let sweep = r#"{"name": "big", "curricula": ["C1", "C2", "C3", "C4"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 2, "episodes": 5000, "steps_per_episode": 10}"#;
    let (st, v) = s.send("POST", "/api/sweeps", &[], "application/json", sweep.as_bytes());
    assert_eq!(st, 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    // 16 trials × 5,000 rows ≈ 16 MB of CSV: more than loopback's socket buffers hold.
    while let Some((lease, token, _)) = s.claim(&[], "w", 0) {
        let rows: Vec<Value> = (1..=5000).map(|e| episode(e, 1.0, 1.0, 1.0, 1.0)).collect();
        assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &json!({"episodes": rows})).0, 200);
        assert_eq!(s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({})).0, 200);
    }
    let addr = s.base.trim_start_matches("http://").to_string();
    // Two clients ask for the CSV and never read a byte of it.
    let stalled: Vec<std::net::TcpStream> = (0..2)
        .map(|_| {
            let mut c = std::net::TcpStream::connect(&addr).unwrap();
            write!(c, "GET /api/sweeps/{id}/episodes.csv HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
            c
        })
        .collect();
    std::thread::sleep(Duration::from_secs(2));
    // A read queued behind the stalled downloads would wait for the coordinator's 30 s request
    // timeout and answer 503; half of that is far above any loaded machine's time for these
    // small reads, so the bound does not depend on how fast the machine is.
    for path in [format!("/api/sweeps/{id}/summary"), format!("/api/sweeps/{id}/figures/waddington.svg")] {
        let t = std::time::Instant::now();
        let (st, _) = s.get_text(&path, &[]);
        assert_eq!(st, 200, "{path}");
        assert!(t.elapsed() < server::REQUEST_TIMEOUT / 2, "{path} took {:?} behind two stalled CSV downloads", t.elapsed());
    }
    drop(stalled);
}

#[test]
fn a_repeated_field_in_a_worker_call_is_refused() {
    let s = TestServer::start();
    create_tiny(&s);
    let (st, v) = s.send("POST", "/api/leases", &[], "application/json", br#"{"worker": "a", "worker": "b", "slot": 0}"#);
    assert_eq!((st, v["code"].as_str()), (400, Some("malformed_json")), "{v}");
}

/// A trial reports the build each of its leases' claims named, for the leases that stored rows:
/// one build, then a second when another build resumes it (a lease that stores nothing adds
/// none); a worker that sends its version alone (older builds) or no header is still leased,
/// and its rows' build is reported as far as it is known.
#[test]
fn a_trial_lists_the_builds_that_stored_its_rows_in_order_and_old_headers_still_claim() {
    let s = TestServer::start();
    create_tiny(&s);
    let (a, b, c) = (format!("0.1.0+{}", "a".repeat(40)), format!("0.1.0+{}-dirty", "b".repeat(40)), format!("0.1.0+{}", "c".repeat(40)));
    let rows = |r: std::ops::RangeInclusive<u32>| json!({"episodes": r.map(|e| episode(e, 1.0, 10.0, 0.5, -300.0)).collect::<Vec<_>>()});
    let builds = |trial: i64| s.get(&format!("/api/trials/{trial}"), &[]).1["builds"].clone();
    let claim = |build: Option<&str>, worker: &str| {
        let headers: Vec<(&str, &str)> = build.map(|b| ("x-waddington-build", b)).into_iter().collect();
        let (lease, token, grant) = s.claim(&headers, worker, 0).expect("a queued trial");
        (lease, token, grant["trial"]["id"].as_i64().unwrap(), grant["episodes_stored"].as_i64().unwrap())
    };
    let release = |lease: i64, token: &str| assert_eq!(s.post(&format!("/api/leases/{lease}/release"), &lease_hdr(token), &json!({})).0, 200);

    let (lease, token, trial, _) = claim(Some(&a), "host-a");
    assert_eq!(builds(trial), json!([]), "no rows, no build");
    assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &rows(1..=3)).0, 200);
    assert_eq!(builds(trial), json!([{"version": "0.1.0", "commit": "a".repeat(40)}]));
    release(lease, &token);
    let (lease, token, again, _) = claim(Some(&c), "host-c");
    assert_eq!(again, trial, "the released trial is first in the queue");
    release(lease, &token);
    let (lease, token, again, stored) = claim(Some(&b), "host-b");
    assert_eq!((again, stored), (trial, 3));
    assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &rows(4..=6)).0, 200);
    assert_eq!(s.post(&format!("/api/leases/{lease}/complete"), &lease_hdr(&token), &json!({})).0, 200);
    let both = json!([{"version": "0.1.0", "commit": "a".repeat(40)}, {"version": "0.1.0", "commit": format!("{}-dirty", "b".repeat(40))}]);
    assert_eq!(builds(trial), both, "the first build, then the one that resumed it; not the one that stored nothing");

    for (header, reported) in [(Some("0.1.0"), json!([{"version": "0.1.0", "commit": null}])), (None, json!([{"version": null, "commit": null}]))] {
        let (lease, token, other, _) = claim(header, "host-old");
        assert_ne!(other, trial);
        assert_eq!(s.post(&format!("/api/leases/{lease}/episodes"), &lease_hdr(&token), &rows(1..=2)).0, 200);
        assert_eq!(builds(other), reported, "header {header:?}");
    }
}

#[test]
fn careless_clients_get_small_answers_and_cannot_mislabel_or_misfile_data() {
    let s = TestServer::start();
    create_tiny(&s);
    let tiny: Value = serde_json::from_str(TINY).unwrap();
    let with = |k: &str, v: Value| {
        let mut t = tiny.clone();
        t[k] = v;
        t
    };
    let validate = |body: &Value| s.post("/api/sweeps/validate", &[], body);
    let fields = |v: &Value| v["fields"].as_array().unwrap().iter().map(|f| f["field"].as_str().unwrap().to_string()).collect::<Vec<_>>();
    let before = snapshot(&s);

    // 500 bad entries of a list: 100 of them named, all counted, the message as short.
    let (st, v) = validate(&with("seeds", json!(vec![1; 500])));
    assert_eq!(st, 422, "{v}");
    assert_eq!((fields(&v).len(), v["fields_total"].as_u64()), (100, Some(499)), "{v}");
    assert!(v["message"].as_str().unwrap().ends_with("and 399 more"), "{v}");
    // A list longer than there are values is one error, not one per entry.
    let (st, v) = validate(&with("tactile", json!(vec!["none"; 1000])));
    assert_eq!((st, fields(&v)), (422, vec!["tactile".to_string()]), "{v}");
    let (st, v) = validate(&with("tags", json!(vec![" "; 1000])));
    assert_eq!((st, fields(&v)), (422, vec!["tags".to_string()]), "{v}");

    // A body is an object: an array is not read field by field.
    let (st, v) = s.send("POST", "/api/sweeps/validate", &[], "application/json", br#"["tiny", null]"#);
    assert_eq!((st, fields(&v)), (422, vec!["body".to_string()]), "{v}");
    let (st, v) = s.send("POST", "/api/leases", &[], "application/json", br#"["w", 0]"#);
    assert_eq!((st, fields(&v)), (422, vec!["body".to_string()]), "{v}");

    // A custom ball's id is a CSV column: no formulas, no line breaks; a preset's id names the preset.
    let ball = |id: &str, mass_kg: f64| {
        json!({"id": id, "mass_kg": mass_kg, "radius_m": 0.035, "x_stiffness_n_per_m": 5.0, "x_damping_ns_per_m": 0.35,
               "z_damping_ns_per_m": 0.5, "rot_damping_nms_per_rad": 0.005})
    };
    for id in ["=HYPERLINK(\"http://x\")", "a\r\nb,c", "@sum"] {
        let (st, v) = validate(&with("objects", json!([ball(id, 0.05)])));
        assert_eq!((st, fields(&v)), (422, vec!["objects[0].id".to_string()]), "{id:?}: {v}");
    }
    let o1 = serde_json::to_value(experiment::ObjectSpec::o1()).unwrap();
    let (st, v) = validate(&with("objects", json!([o1])));
    assert_eq!(st, 200, "O1 spelt out as it is stored: {v}");
    let (st, v) = validate(&with("objects", json!([ball("O1", 0.5)])));
    assert_eq!((st, fields(&v)), (422, vec!["objects[0].id".to_string()]), "{v}");
    // A custom curriculum under a preset's id must be that preset.
    let c1 = serde_json::to_value(experiment::Curriculum::preset("C1", 6).unwrap()).unwrap();
    let (st, v) = validate(&with("curricula", json!([c1])));
    assert_eq!(st, 200, "C1 spelt out as it is stored: {v}");
    let mut posing = c1.clone();
    posing["id"] = json!("c3");
    let (st, v) = validate(&with("curricula", json!([posing])));
    assert_eq!((st, fields(&v)), (422, vec!["curricula[0].id".to_string()]), "{v}");

    // A read that takes no filters says so rather than ignoring one.
    let (st, v) = s.get("/api/sweeps/1/trials?state=done", &[]);
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")), "{v}");
    let (st, v) = s.get("/api/sweeps/1/summary?foo=1", &[]);
    assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")), "{v}");
    for path in ["/healthz?zz=1", "/api/vocabulary?zz=1", "/api/workers?zz=1", "/api/events?zz=1"] {
        let (st, v) = s.get(path, &[]);
        assert_eq!((st, v["code"].as_str()), (400, Some("bad_request")), "{path}: {v}");
    }
    assert_eq!(s.get("/api/sweeps/1/trials", &[]).0, 200);
    assert_eq!(snapshot(&s), before, "refused requests changed the database");

    // A replay has at most the trial's steps per episode (50 here).
    let (lease, token, _) = s.claim(&[], "w", 0).unwrap();
    let mut long = tiny_replay(2);
    long.steps = 1000;
    long.every = 80;
    long.frames.truncate(experiment::replay::frame_steps(1000, 80).count());
    let (st, v) =
        s.send("PUT", &format!("/api/leases/{lease}/replays/2"), &lease_hdr(&token), "application/json", &serde_json::to_vec(&long).unwrap());
    assert_eq!((st, fields(&v)), (422, vec!["steps".to_string()]), "{v}");
    // A header cannot add a worker that never claimed; the lease's own worker is listed.
    let hb = |name: &str| {
        let headers = [("x-lease-token", token.as_str()), ("x-waddington-worker", name)];
        s.send("POST", &format!("/api/leases/{lease}/heartbeat"), &headers, "application/json", b"{}").0
    };
    assert_eq!((hb("ghost"), hb("w")), (200, 200));
    let (_, workers) = s.get("/api/workers", &[]);
    let names: Vec<&str> = workers["workers"].as_array().unwrap().iter().map(|w| w["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["w"], "{workers}");

    // Seeds counted past the largest allowed: the answer says what to do instead.
    let top = with("seeds", json!([experiment::sweep::MAX_SEED]));
    let (st, created) = s.post("/api/sweeps", &[], &top);
    assert_eq!(st, 201, "{created}");
    let (st, v) = s.post(&format!("/api/sweeps/{}/seeds", created["id"]), &[], &json!({"seeds": 2}));
    assert_eq!((st, fields(&v)), (422, vec!["seeds".to_string()]), "{v}");
    assert!(v["message"].as_str().unwrap().contains("give a list of seeds"), "{v}");
}

/// 16 custom curricula of 16 phases × 625 seeds: 10,000 trials from 12 kB of JSON.
fn heaviest_definition() -> Value {
    let curricula: Vec<Value> = (1..=16)
        .map(|k| {
            let phases: Vec<Value> = (0..16).map(|p| json!({"c_l": 0.49, "c_r": ((k + p) % 3) as f64 * 0.25, "episodes": 1})).collect();
            json!({"id": format!("K{k}"), "phases": phases})
        })
        .collect();
    json!({"name": "heavy", "curricula": curricula, "tactile": ["3d"], "objects": ["O1"], "seeds": 625, "episodes": 16, "steps_per_episode": 10})
}

/// Round four: expanding and planning 10,000 trials took about a second of CPU (4–7 s on the
/// machine of the probe) on the async runtime, and two such validations at once held both its
/// threads, so a health check (and every heartbeat and row upload) waited for them. They run
/// off the runtime now, one at a time. The check is relative, within one run: the health check
/// sent while both are being planned is answered in well under a quarter of the time one
/// validation takes (before the mend it waited for most of it).
#[test]
fn heavy_validations_leave_the_runtime_free() {
    use std::time::Instant;
    let s = TestServer::start();
    let body = serde_json::to_vec(&heaviest_definition()).unwrap();
    assert!(body.len() < 16 << 10, "{} bytes", body.len());
    let validations: Vec<_> = (0..2)
        .map(|_| {
            let (base, body) = (s.base.clone(), body.clone());
            std::thread::spawn(move || {
                let agent = ureq::Agent::new_with_config(
                    ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(120))).build(),
                );
                let sent = Instant::now();
                let mut r = agent.post(format!("{base}/api/sweeps/validate")).header("content-type", "application/json").send(&body[..]).unwrap();
                let took = sent.elapsed();
                let v: Value = r.body_mut().with_config().limit(1 << 30).read_json().unwrap();
                (r.status().as_u16(), v["trials"].as_u64(), took)
            })
        })
        .collect();
    // Both requests are in (their bodies are small) and being planned.
    std::thread::sleep(Duration::from_millis(100));
    let sent = Instant::now();
    let (st, _) = s.get("/healthz", &[]);
    let health = sent.elapsed();
    assert_eq!(st, 200);
    let taken: Vec<Duration> = validations
        .into_iter()
        .map(|v| {
            let (st, trials, took) = v.join().unwrap();
            assert_eq!((st, trials), (200, Some(10_000)));
            took
        })
        .collect();
    let fastest = taken.iter().min().unwrap();
    assert!(health * 4 < *fastest, "the health check took {health:?} while validations took {taken:?}: it waited for them");
}

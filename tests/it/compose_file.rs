//! No Docker engine runs on the build machines, so this checks docker-compose.yml against the
//! binaries themselves: every flag a service passes must be one the subcommand really accepts
//! (ours, and Litestream's), the ports, volume and health check must agree with the
//! coordinator's `--listen` and `--db`, workers must point at the coordinator's service name and
//! port, and Litestream must replicate the coordinator's file, restore it before it starts and
//! stop after it.

use std::process::Command;

use yaml_serde::Value;

use crate::common::assert_litestream_flags_accepted;

fn compose() -> Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docker-compose.yml")).unwrap();
    yaml_serde::from_str(&text).unwrap()
}

fn command_of(service: &Value) -> Vec<String> {
    service["command"].as_sequence().expect("command is a list").iter().map(|v| v.as_str().unwrap().to_string()).collect()
}

/// The value following `flag` in an argument list.
pub(crate) fn flag_value<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).map(String::as_str)
}

/// The `--long` flags a subcommand's `--help` lists.
pub(crate) fn accepted_flags(subcommand: &str) -> Vec<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_waddington")).args([subcommand, "--help"]).output().unwrap();
    assert!(out.status.success(), "`waddington {subcommand} --help` failed");
    String::from_utf8(out.stdout)
        .unwrap()
        .split(|c: char| c.is_whitespace() || c == ',' || c == '=' || c == '[' || c == '<')
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .map(str::to_string)
        .collect()
}

pub(crate) fn assert_flags_accepted(args: &[String]) {
    let accepted = accepted_flags(&args[0]);
    for flag in args.iter().filter(|a| a.starts_with("--")) {
        assert!(accepted.contains(flag), "`waddington {}` does not accept {flag}; it accepts {accepted:?}", args[0]);
    }
}

#[test]
fn services_use_only_flags_the_binary_accepts() {
    let c = compose();
    let coordinator = command_of(&c["services"]["coordinator"]);
    let worker = command_of(&c["services"]["worker"]);
    assert_eq!(coordinator[0], "serve");
    assert_eq!(worker[0], "work");
    assert_flags_accepted(&coordinator);
    assert_flags_accepted(&worker);
}

#[test]
fn coordinator_port_volume_and_health_check_agree_with_its_flags() {
    let c = compose();
    let svc = &c["services"]["coordinator"];
    let args = command_of(svc);
    let listen = flag_value(&args, "--listen").expect("--listen");
    let port = listen.rsplit(':').next().unwrap();
    assert!(!listen.starts_with("127."), "in a container the coordinator must listen on all interfaces");

    let ports: Vec<&str> = svc["ports"].as_sequence().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
    assert!(ports.iter().any(|p| p.ends_with(&format!(":{port}"))), "ports {ports:?} do not publish {port}");

    let health: Vec<&str> = svc["healthcheck"]["test"].as_sequence().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert!(health.iter().any(|a| *a == format!("http://127.0.0.1:{port}/healthz")), "health check {health:?}");

    let db = flag_value(&args, "--db").expect("--db");
    let volumes: Vec<&str> = svc["volumes"].as_sequence().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let (volume, mount) = volumes[0].split_once(':').unwrap();
    assert!(db.starts_with(&format!("{mount}/")), "--db {db} is not on the volume mounted at {mount}");
    assert!(c["volumes"].get(volume).is_some(), "named volume {volume} is not declared");

    // Tokens come from the environment, as `serve` reads them.
    let env = &svc["environment"];
    assert!(env.get("WADDINGTON_WORKER_TOKEN").is_some() && env.get("WADDINGTON_ADMIN_TOKEN").is_some());
}

#[test]
fn workers_point_at_the_coordinator_service_and_scale() {
    let c = compose();
    let coordinator_args = command_of(&c["services"]["coordinator"]);
    let port = flag_value(&coordinator_args, "--listen").unwrap().rsplit(':').next().unwrap().to_string();
    let worker = &c["services"]["worker"];
    let args = command_of(worker);
    assert_eq!(flag_value(&args, "--server"), Some(format!("http://coordinator:{port}").as_str()));
    assert!(worker.get("container_name").is_none(), "a fixed container name prevents --scale");
    assert!(worker.get("ports").is_none(), "published worker ports prevent --scale");
    assert!(worker["environment"].get("WADDINGTON_WORKER_TOKEN").is_some());
}

#[test]
fn dockerfile_builds_the_binary_and_ships_the_dashboard() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Dockerfile")).unwrap();
    assert!(text.contains("cargo build --release --locked --bin waddington"));
    let c = compose();
    let web = flag_value(&command_of(&c["services"]["coordinator"]), "--web-dir").unwrap().to_string();
    assert!(text.contains(&format!("/src/web {web}")), "the image must hold web/ at {web}");
    assert!(text.contains("curl"), "the health check uses curl, so the image must have it");
}

/// deploy/litestream.yml, which both Litestream services read.
pub(crate) fn litestream_config() -> (String, Value) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/litestream.yml")).unwrap();
    let config = yaml_serde::from_str(&text).unwrap();
    (text, config)
}

fn strings(v: &Value) -> Vec<&str> {
    v.as_sequence().unwrap_or_else(|| panic!("not a list: {v:?}")).iter().map(|v| v.as_str().unwrap()).collect()
}

#[test]
fn litestream_replicates_the_coordinators_file_restores_it_before_the_coordinator_starts_and_stops_after_it() {
    let c = compose();
    let services = &c["services"];
    let coordinator = command_of(&services["coordinator"]);
    assert!(coordinator.iter().any(|a| a == "--external-checkpoints"), "Litestream runs the checkpoints: {coordinator:?}");
    let db = flag_value(&coordinator, "--db").unwrap();
    let data = strings(&services["coordinator"]["volumes"])[0];
    let (_, config) = litestream_config();
    let replicated = &config["dbs"][0];
    assert_eq!(replicated["path"].as_str(), Some(db), "Litestream replicates the coordinator's --db");
    let replica = replicated["replica"]["path"].as_str().expect("a file replica");

    let image = services["litestream"]["image"].as_str().unwrap();
    assert!(image.starts_with("litestream/litestream:0.5."), "a pinned Litestream 0.5 (the version the tests run): {image}");
    for name in ["restore", "litestream"] {
        let svc = &services[name];
        assert_eq!(svc["image"].as_str(), Some(image), "{name}");
        let args = command_of(svc);
        assert_litestream_flags_accepted(&args);
        assert_eq!(flag_value(&args, "-config"), Some("/etc/litestream.yml"), "{name}");
        let volumes = strings(&svc["volumes"]);
        assert!(volumes.contains(&data), "{name} mounts the coordinator's volume as it does ({data}): {volumes:?}");
        assert!(volumes.contains(&"./deploy/litestream.yml:/etc/litestream.yml:ro"), "{name}: {volumes:?}");
        let on_replica = volumes.iter().find_map(|v| v.split_once(':').filter(|(_, m)| replica.starts_with(&format!("{m}/"))));
        let (volume, _) = on_replica.unwrap_or_else(|| panic!("{name}: the replica {replica} is on no mounted volume: {volumes:?}"));
        assert!(c["volumes"].get(volume).is_some() && !data.starts_with(&format!("{volume}:")), "the replica has a volume of its own: {volume}");
    }
    let restore = command_of(&services["restore"]);
    assert_eq!(restore[0], "restore");
    assert!(
        restore.iter().any(|a| a == "-if-db-not-exists") && restore.iter().any(|a| a == "-if-replica-exists"),
        "never over a study, nor failing on a first start: {restore:?}"
    );
    assert_eq!(restore.last().map(String::as_str), Some(db));
    assert_eq!(command_of(&services["litestream"])[0], "replicate");
    // Compose starts a service after those it depends on and stops it before them.
    assert_eq!(services["litestream"]["depends_on"]["restore"]["condition"], "service_completed_successfully");
    assert!(services["coordinator"]["depends_on"].get("litestream").is_some(), "the coordinator stops before Litestream");
}

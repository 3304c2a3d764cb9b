//! No Slurm or Kubernetes runs on the build machines, so this checks `deploy/` against the
//! binary itself, as `compose_file.rs` does for docker-compose.yml: every flag a command passes
//! must be one the subcommand accepts, workers must take their token from the environment and
//! use one slot per core they are given, the Kubernetes coordinator's port, volume, probes
//! and Service must agree with its `--listen` and `--db`, and its Litestream containers must
//! restore onto its volume before it starts and replicate it beside it, with the configuration
//! of deploy/litestream.yml.

use yaml_serde::Value;

use crate::common::assert_litestream_flags_accepted;
use crate::compose_file::{assert_flags_accepted, flag_value, litestream_config};

fn read(path: &str) -> String {
    std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The arguments of the batch script's `exec "$WADDINGTON" …` line (continuations joined,
/// shell quotes dropped).
fn slurm_command(script: &str) -> Vec<String> {
    let joined = script.replace("\\\n", " ");
    let line = joined.lines().find(|l| l.trim_start().starts_with("exec ")).expect("an exec line");
    line.split_whitespace().skip(2).map(|w| w.trim_matches('"').to_string()).collect()
}

#[test]
fn slurm_array_runs_workers_with_the_binarys_flags_one_slot_per_core_and_the_token_from_the_environment() {
    let script = read("deploy/slurm/waddington-work.sbatch");
    let args = slurm_command(&script);
    assert_eq!(args[0], "work");
    assert_flags_accepted(&args);
    assert_eq!(flag_value(&args, "--slots"), Some("${SLURM_CPUS_PER_TASK:-1}"), "one slot per allocated core");
    assert!(args.iter().all(|a| a != "--token") && !script.contains("--token"), "the token must not be on the command line");
    assert!(script.contains("WADDINGTON_WORKER_TOKEN:?"), "the script must insist on the token in the environment");
    let directives: Vec<&str> = script.lines().filter_map(|l| l.strip_prefix("#SBATCH ")).collect();
    assert!(directives.iter().any(|d| d.starts_with("--array=")), "an array job");
    assert!(directives.iter().any(|d| d.starts_with("--cpus-per-task=")));
    // SIGTERM to the batch shell, which exec has made the worker: slots checkpoint and release.
    assert!(directives.iter().any(|d| d.starts_with("--signal=B:TERM@")) && script.contains("exec \"$WADDINGTON\" work"));
    // Every #SBATCH line comes before the first command, or Slurm ignores it.
    let first_command = script.lines().position(|l| !l.starts_with('#') && !l.trim().is_empty()).unwrap();
    assert!(script.lines().skip(first_command).all(|l| !l.starts_with("#SBATCH")));
}

fn manifests(path: &str) -> Vec<Value> {
    read(path).split("\n---\n").map(|doc| yaml_serde::from_str(doc).unwrap()).collect()
}

fn of_kind<'a>(docs: &'a [Value], kind: &str) -> &'a Value {
    docs.iter().find(|d| d["kind"] == kind).unwrap_or_else(|| panic!("no {kind}"))
}

fn args_of(container: &Value) -> Vec<String> {
    container["args"].as_sequence().expect("args is a list").iter().map(|v| v.as_str().unwrap().to_string()).collect()
}

fn secret_env(container: &Value, name: &str) -> bool {
    container["env"].as_sequence().unwrap().iter().any(|e| e["name"] == name && e["valueFrom"]["secretKeyRef"]["name"] == "waddington-tokens")
}

#[test]
fn kubernetes_coordinator_statefulset_volume_probes_and_service_agree_with_its_flags() {
    let docs = manifests("deploy/k8s/coordinator.yaml");
    let (set, service) = (of_kind(&docs, "StatefulSet"), of_kind(&docs, "Service"));
    assert_eq!(set["spec"]["replicas"], 1, "SQLite has one writer: one coordinator");
    let pod = &set["spec"]["template"];
    let c = &pod["spec"]["containers"][0];
    let args = args_of(c);
    assert_eq!(args[0], "serve");
    assert_flags_accepted(&args);

    let listen = flag_value(&args, "--listen").unwrap();
    assert!(listen.starts_with("0.0.0.0:"), "in a pod the coordinator must listen on all interfaces");
    let port: u64 = listen.rsplit(':').next().unwrap().parse().unwrap();
    let container_port = &c["ports"][0];
    assert_eq!(container_port["containerPort"].as_u64(), Some(port));
    for probe in ["readinessProbe", "livenessProbe"] {
        assert_eq!(c[probe]["httpGet"]["path"], "/healthz");
        assert_eq!(c[probe]["httpGet"]["port"], container_port["name"]);
    }

    let db = flag_value(&args, "--db").unwrap();
    let mount = c["volumeMounts"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|m| db.starts_with(&format!("{}/", m["mountPath"].as_str().unwrap())))
        .expect("--db on a mounted volume");
    let claims = set["spec"]["volumeClaimTemplates"].as_sequence().unwrap();
    assert!(claims.iter().any(|t| t["metadata"]["name"] == mount["name"]), "the SQLite file's volume is a claim that follows the pod");
    assert!(secret_env(c, "WADDINGTON_WORKER_TOKEN") && secret_env(c, "WADDINGTON_ADMIN_TOKEN"));

    // The Service selects the pod and forwards to the coordinator's port.
    for (k, v) in service["spec"]["selector"].as_mapping().unwrap() {
        assert_eq!(&pod["metadata"]["labels"][k.as_str().unwrap()], v, "the Service must select the coordinator pod");
    }
    assert_eq!(set["spec"]["serviceName"], service["metadata"]["name"]);
    let target = &service["spec"]["ports"][0]["targetPort"];
    assert!(*target == container_port["name"] || target.as_u64() == Some(port));
}

#[test]
fn kubernetes_workers_point_at_the_service_with_one_slot_per_requested_core() {
    let coordinator = manifests("deploy/k8s/coordinator.yaml");
    let service = of_kind(&coordinator, "Service");
    let docs = manifests("deploy/k8s/worker.yaml");
    let deployment = of_kind(&docs, "Deployment");
    assert!(deployment["spec"]["replicas"].as_u64().is_some(), "a Deployment you scale");
    let c = &deployment["spec"]["template"]["spec"]["containers"][0];
    let args = args_of(c);
    assert_eq!(args[0], "work");
    assert_flags_accepted(&args);
    let url = format!("http://{}:{}", service["metadata"]["name"].as_str().unwrap(), service["spec"]["ports"][0]["port"].as_u64().unwrap());
    assert_eq!(flag_value(&args, "--server"), Some(url.as_str()));
    assert_eq!(flag_value(&args, "--slots"), c["resources"]["requests"]["cpu"].as_str(), "one slot per requested core");
    assert!(secret_env(c, "WADDINGTON_WORKER_TOKEN") && !args.iter().any(|a| a == "--token"));
    let secret = manifests("deploy/k8s/secret.example.yaml");
    let keys = of_kind(&secret, "Secret")["stringData"].as_mapping().unwrap().keys().map(|k| k.as_str().unwrap().to_string()).collect::<Vec<_>>();
    assert_eq!(keys, ["worker-token", "admin-token"], "the keys both manifests read");
}

fn mount_path<'a>(container: &'a Value, volume: &str) -> Option<&'a str> {
    container["volumeMounts"].as_sequence()?.iter().find(|m| m["name"] == volume).and_then(|m| m["mountPath"].as_str())
}

#[test]
fn kubernetes_litestream_restores_onto_the_coordinators_volume_before_it_starts_and_replicates_it_beside_it() {
    let docs = manifests("deploy/k8s/coordinator.yaml");
    let set = of_kind(&docs, "StatefulSet");
    let pod = &set["spec"]["template"]["spec"];
    let coordinator = &pod["containers"][0];
    let args = args_of(coordinator);
    assert!(args.iter().any(|a| a == "--external-checkpoints"), "Litestream runs the checkpoints: {args:?}");
    let db = flag_value(&args, "--db").unwrap();
    let data = coordinator["volumeMounts"][0]["name"].as_str().unwrap();

    // The configuration is deploy/litestream.yml's, to the byte, from the pod's ConfigMap.
    let config_map = of_kind(&docs, "ConfigMap");
    let (text, config) = litestream_config();
    // (Its last newline is the one before the next document's `---`.)
    assert_eq!(
        config_map["data"]["litestream.yml"].as_str().map(str::trim_end),
        Some(text.trim_end()),
        "the ConfigMap holds deploy/litestream.yml as it is"
    );
    let volume = pod["volumes"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|v| v["configMap"]["name"] == config_map["metadata"]["name"])
        .expect("the ConfigMap as a volume");
    let replica = config["dbs"][0]["replica"]["path"].as_str().expect("a file replica");
    assert_eq!(config["dbs"][0]["path"].as_str(), Some(db));

    // An init container that restores, then a native sidecar (restartPolicy: Always, so it
    // starts before the coordinator and stops after it) that replicates.
    let init = pod["initContainers"].as_sequence().expect("init containers");
    let (restore, sidecar) = (&init[0], &init[1]);
    assert!(restore.get("restartPolicy").is_none(), "the restore runs to its end before the rest starts");
    assert_eq!(sidecar["restartPolicy"], "Always");
    let restore_args = args_of(restore);
    assert_eq!(restore_args[0], "restore");
    assert!(restore_args.iter().any(|a| a == "-if-db-not-exists") && restore_args.iter().any(|a| a == "-if-replica-exists"), "{restore_args:?}");
    assert_eq!(restore_args.last().map(String::as_str), Some(db));
    assert_eq!(args_of(sidecar)[0], "replicate");
    let claims = set["spec"]["volumeClaimTemplates"].as_sequence().unwrap();
    for c in [restore, sidecar] {
        let args = args_of(c);
        assert_litestream_flags_accepted(&args);
        assert_eq!(c["image"], init[1]["image"]);
        assert!(c["image"].as_str().unwrap().starts_with("litestream/litestream:0.5."), "{:?}", c["image"]);
        assert_eq!(mount_path(c, data), mount_path(coordinator, data), "the coordinator's volume where it has it");
        let config_at = c["volumeMounts"].as_sequence().unwrap().iter().find(|m| m["name"] == volume["name"]).expect("the configuration mounted");
        assert_eq!(flag_value(&args, "-config"), config_at["mountPath"].as_str());
        assert_eq!(config_at["subPath"], "litestream.yml");
        let on_replica =
            c["volumeMounts"].as_sequence().unwrap().iter().find(|m| replica.starts_with(&format!("{}/", m["mountPath"].as_str().unwrap())));
        let replica_volume = on_replica.unwrap_or_else(|| panic!("the replica {replica} is on no mounted volume"))["name"].as_str().unwrap();
        assert!(replica_volume != data && claims.iter().any(|t| t["metadata"]["name"] == replica_volume), "the replica has a claim of its own");
    }
}

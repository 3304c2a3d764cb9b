//! The Python client a researcher generates from api.yaml with openapi-python-client, unedited,
//! against a real coordinator and a real worker: the generator must warn about nothing, and
//! clients/python/smoke.py must create a sweep from the typed definition model, watch it end and
//! read every result through the client's models, with no field the contract leaves undeclared.

use std::path::PathBuf;
use std::process::Command;

use crate::common::{free_port, repo, temp_dir, Coordinator};

/// `openapi-python-client` on PATH (`cargo xtask test` installs it, pinned, into its virtual
/// environment, whose python has the client's own dependencies: httpx, attrs, dateutil).
fn generator() -> PathBuf {
    let found =
        std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()).map(|dir| dir.join("openapi-python-client")).find(|p| p.is_file());
    found.unwrap_or_else(|| {
        panic!("the Python client test needs openapi-python-client on PATH: `cargo xtask test` installs it (or pip install openapi-python-client==0.29.1)")
    })
}

#[test]
fn the_generated_python_client_drives_a_real_coordinator_unedited() {
    let generator = generator();
    let python = generator.with_file_name("python");
    let python = if python.is_file() { python } else { PathBuf::from("python3") };
    let dir = temp_dir("python-client");
    let package = dir.join("client/waddington_client");
    let out = Command::new(&generator)
        .args(["generate", "--meta", "none", "--path"])
        .arg(repo().join("api.yaml"))
        .arg("--config")
        .arg(repo().join("clients/python/config.yml"))
        .arg("--output-path")
        .arg(&package)
        .output()
        .expect("openapi-python-client runs");
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "openapi-python-client failed:\n{said}");
    assert!(!said.to_lowercase().contains("warning"), "openapi-python-client warned about api.yaml:\n{said}");
    assert!(package.join("models/sweep_definition.py").is_file(), "no sweep-definition model generated:\n{said}");

    let token = "python-client-admin";
    let coordinator = Coordinator::start(&dir, free_port(), &["--admin-token", token, "--worker-token", "python-client-worker"]);
    let mut worker = coordinator.worker("py", &["--token", "python-client-worker"]);
    let out = Command::new(&python)
        .arg(repo().join("clients/python/smoke.py"))
        .args(["--url", &coordinator.base, "--token", token, "--timeout-s", "300"])
        .env("PYTHONPATH", dir.join("client"))
        .output()
        .expect("python runs");
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    worker.sigterm();
    assert!(
        out.status.success(),
        "the smoke script failed:\n{said}\ncoordinator log:\n{}\nworker log:\n{}",
        coordinator.proc.log_text(),
        worker.log_text()
    );
    assert!(said.contains("every field declared"), "{said}");
}

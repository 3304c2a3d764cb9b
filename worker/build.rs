//! Names the git commit this build was compiled from, as `WADDINGTON_COMMIT` (read by
//! `worker::COMMIT`): `git rev-parse HEAD`, with `-dirty` when a tracked file of the sources
//! below differs from that commit (`git status --porcelain --untracked-files=no`; an untracked
//! file is compiled in only once a tracked one names it, which marks the tree), and "unknown"
//! without git or outside a repository (a Docker build whose context has no `.git`).
//!
//! It lives in `worker`, not `experiment`: every crate depends on `experiment`, and this script
//! reruns whenever a source file changes, which would rebuild the whole workspace each time;
//! here only `worker` and the binary are rebuilt, and they are anyway.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What goes into the binary, relative to the workspace root: the dirty check looks only at
/// these, and a change to any of them reruns this script (docs and tests elsewhere do not).
const SOURCES: &[&str] = &["Cargo.toml", "Cargo.lock", "src", "experiment", "sim", "ppo", "worker", "server", "figures", "migrations"];

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let root = manifest.parent().expect("worker/ sits in the workspace root");
    for source in SOURCES {
        println!("cargo:rerun-if-changed={}", root.join(source).display());
    }
    let commit = match git(root, &["rev-parse", "HEAD"]) {
        Some(head) => {
            // HEAD names a branch whose ref moves on each commit (in its own file or, once
            // packed, in packed-refs): a path that does not exist would rerun this every build.
            let mut watched = vec!["HEAD".to_string(), "packed-refs".to_string()];
            watched.extend(git(root, &["symbolic-ref", "-q", "HEAD"]));
            for name in watched {
                if let Some(path) = git(root, &["rev-parse", "--git-path", &name]).map(|p| root.join(p)).filter(|p| p.exists()) {
                    println!("cargo:rerun-if-changed={}", path.display());
                }
            }
            let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            status.extend(SOURCES);
            match git(root, &status) {
                Some(changes) if changes.is_empty() => head,
                Some(_) => format!("{head}-dirty"),
                None => "unknown".to_string(),
            }
        }
        None => "unknown".to_string(),
    };
    println!("cargo:rustc-env=WADDINGTON_COMMIT={commit}");
}

/// `git args…` run in `dir`: its trimmed standard output, or None when git is missing or fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git").arg("-C").arg(dir).args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

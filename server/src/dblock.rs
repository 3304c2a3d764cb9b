//! One coordinator per database: an exclusive lock on `<db>.lock`, held while the coordinator
//! runs, naming its holder. A second `serve` on the same file would otherwise start without a
//! word and give every active lease a fresh TTL at start-up.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use crate::error::ApiError;

/// The held lock; released when dropped (and by the OS when the process dies).
#[derive(Debug)]
pub struct DbLock {
    _file: File,
}

/// The lock file of the database at `db`.
pub fn lock_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".lock");
    PathBuf::from(name)
}

impl DbLock {
    /// Takes the lock, or says who holds it.
    pub fn acquire(db: &Path, listen: SocketAddr) -> Result<DbLock, ApiError> {
        let path = lock_path(db);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| ApiError::Internal(format!("opening the database's lock file {}: {e}", path.display())))?;
        if let Err(e) = file.try_lock() {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = if holder.trim().is_empty() { "another process".to_string() } else { holder.trim().to_string() };
            return Err(ApiError::Internal(format!(
                "the database {} is in use by another coordinator ({holder}; {e}): one coordinator per database",
                db.display()
            )));
        }
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = write!(file, "pid {} listening on {listen}", std::process::id());
        Ok(DbLock { _file: file })
    }
}

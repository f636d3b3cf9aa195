//! One writer per dataset directory: an advisory lock on `DIR/.drape.lock`, held for the whole
//! of a `drape generate` run.
//!
//! Two generators on one `--out` each saw the other's shards half-written, removed each other's
//! partial files and renamed over each other's shards, and both reported success. The lock is
//! `flock(2)` (std's `File::try_lock`): the kernel drops it when the holder exits, however it
//! exits, so a killed run never leaves a stale lock behind, and the file's existence means
//! nothing by itself. The holder writes its PID into the file so that the refusal can name it.

use crate::error::{Error, IoContext, Result};
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside a dataset directory.
pub const LOCK_FILE: &str = ".drape.lock";

/// A held dataset lock; dropping it releases the lock.
#[derive(Debug)]
pub struct DatasetLock {
    file: File,
    path: PathBuf,
    dir: PathBuf,
}

impl DatasetLock {
    /// Takes the lock of dataset directory `dir` (which must exist), or refuses at once,
    /// naming the PID of the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .at(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // The holder may be between truncating and writing its PID: then it is unknown.
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(Error::Locked {
                    path: dir.into(),
                    holder: if holder.is_empty() {
                        "unknown PID".into()
                    } else {
                        format!("PID {holder}")
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e).at(&path),
        }
        file.set_len(0).at(&path)?;
        file.rewind().at(&path)?;
        writeln!(file, "{}", std::process::id()).at(&path)?;
        file.flush().at(&path)?;
        Ok(Self {
            file,
            path,
            dir: dir.into(),
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The dataset directory it locks.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl Drop for DatasetLock {
    fn drop(&mut self) {
        // Closing the file releases the lock too; unlocking first says so plainly.
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_with_the_first_ones_pid() {
        let dir = std::env::temp_dir().join(format!("drape-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = DatasetLock::acquire(&dir).unwrap();
        // flock locks belong to the open file description, so a second open in this process
        // conflicts just as another process would.
        let e = DatasetLock::acquire(&dir).unwrap_err().to_string();
        assert!(e.contains(&format!("PID {}", std::process::id())), "{e}");
        drop(first);
        DatasetLock::acquire(&dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }
}

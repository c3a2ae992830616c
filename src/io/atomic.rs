//! Whole-or-nothing file writes: write to a temporary sibling, fsync, then
//! rename, so a failed run never leaves a half-written output behind.
//!
//! The rename goes to the target's real path: a symlinked output keeps its
//! link (the file it points to is replaced), and a target that is not a
//! regular file (a device such as `/dev/stdout`, a FIFO, a folder) is
//! refused rather than replaced. `-` means standard output. The temporary
//! file lives in the target's folder (a rename across file systems is not
//! atomic), is removed on every failure path, and is listed while it
//! exists so that a SIGINT/SIGTERM handler in the binary can remove it
//! ([`remove_temp_files`]). Errors name the target, not the temporary file.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Temporary files being written right now (for the signal handler).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Distinguishes temporary files of concurrent writes in one process.
static SERIAL: AtomicU64 = AtomicU64::new(0);
/// Symlink hops followed before giving up (the kernel's own limit is 40).
const MAX_LINK_HOPS: usize = 40;

/// Write `bytes` to `path` atomically (temporary file in the same folder,
/// fsync, then rename); `-` writes to standard output.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if path.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(bytes)
            .and_then(|_| out.flush())
            .map_err(|e| Error::output(path, e));
    }
    let target = real_target(path)?;
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::output(path, e))?;
    }
    let file_name = target
        .file_name()
        .ok_or_else(|| Error::output(path, "not a file path"))?
        .to_string_lossy();
    let tmp = target.with_file_name(format!(
        ".{file_name}.{}.{}.tmp",
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    live().push(tmp.clone());
    let written = write_and_rename(&tmp, &target, bytes);
    live().retain(|p| p != &tmp);
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::output(path, e)
    })
}

/// Write UTF-8 text to `path` atomically.
pub(crate) fn write_text_atomic(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, text.as_bytes())
}

/// Remove the temporary files of writes in progress (called from a signal
/// handler thread before the process exits; nothing else is done).
pub fn remove_temp_files() {
    for p in live().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

fn write_and_rename(tmp: &Path, target: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(tmp, target)
}

/// The path the rename must replace: `path` with its symlinks followed
/// (also a dangling one, whose target is created), refusing anything that
/// exists and is not a regular file.
fn real_target(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINK_HOPS {
        match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(Error::output(path, e)),
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p).map_err(|e| Error::output(path, e))?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            Ok(m) if m.is_file() => return Ok(p),
            Ok(m) => {
                let what = kind(&m.file_type());
                return Err(Error::output(
                    path,
                    format!("{} is {what}, not a regular file; refusing to replace it (use - for standard output)", p.display()),
                ));
            }
        }
    }
    Err(Error::output(
        path,
        format!("more than {MAX_LINK_HOPS} symbolic links"),
    ))
}

fn kind(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rouleau-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }

    #[test]
    fn a_symlinked_target_keeps_its_link_and_the_file_it_names_is_replaced() {
        let d = scratch("link");
        std::fs::write(d.join("real.csv"), "old").unwrap();
        std::os::unix::fs::symlink("real.csv", d.join("link.csv")).unwrap();
        write_atomic(&d.join("link.csv"), b"new").unwrap();
        let link_kept = std::fs::symlink_metadata(d.join("link.csv"))
            .unwrap()
            .file_type()
            .is_symlink();
        let text = std::fs::read_to_string(d.join("real.csv")).unwrap();
        std::fs::remove_dir_all(&d).ok();
        assert!(link_kept);
        assert_eq!(text, "new");
    }

    #[test]
    fn a_fifo_or_folder_target_is_refused_and_named() {
        let d = scratch("special");
        let fifo = d.join("pipe.csv");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let e = write_atomic(&fifo, b"x").unwrap_err().to_string();
        std::fs::create_dir_all(d.join("dir.csv")).unwrap();
        let e2 = write_atomic(&d.join("dir.csv"), b"x")
            .unwrap_err()
            .to_string();
        let is_fifo = std::fs::symlink_metadata(&fifo).unwrap().file_type();
        let left = leftovers(&d);
        std::fs::remove_dir_all(&d).ok();
        assert!(e.contains("pipe.csv") && e.contains("FIFO"), "{e}");
        assert!(e2.contains("dir.csv") && e2.contains("folder"), "{e2}");
        assert!(std::os::unix::fs::FileTypeExt::is_fifo(&is_fifo));
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn a_failed_write_names_the_target_and_leaves_no_temp_file() {
        // A 250-byte name is legal; its temporary sibling's is not (> 255).
        let d = scratch("fail");
        let target = d.join(format!("{}.csv", "a".repeat(246)));
        let e = write_atomic(&target, b"x").unwrap_err().to_string();
        let left = leftovers(&d);
        let written = target.exists();
        std::fs::remove_dir_all(&d).ok();
        assert!(e.contains(&"a".repeat(246)) && !e.contains(".tmp"), "{e}");
        assert!(left.is_empty() && !written, "{left:?}");
    }
}

//! Atomic file writes: the bytes go to a temporary file in the destination's folder, which is
//! flushed to disk and then renamed over the destination, so a reader never sees a partial file
//! and a failed write leaves any previous file intact.
//!
//! On Linux the temporary file is first an unnamed inode (`O_TMPFILE`): it only gets a name,
//! `.phrit-*.tmp`, once it is complete and on disk, just before the rename. A process killed
//! mid-write therefore leaves nothing behind at all; elsewhere (or on file systems without
//! `O_TMPFILE`) a kill can leave a hidden `.phrit-*.tmp`, never a partial destination.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_all_atomic(&[(path, bytes)])
}

/// Flushes a staged file and gives it ordinary permissions (temporary files start as 0600).
fn finish(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    file.sync_all()
}

fn folder(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A complete, flushed file waiting to be renamed over its destination.
enum Staged {
    /// A named temporary file (deleted on drop unless persisted).
    Named(tempfile::NamedTempFile),
    /// An unnamed file given a name only now, when complete (Linux `O_TMPFILE`).
    #[cfg(target_os = "linux")]
    Linked(PathBuf),
}

impl Staged {
    fn persist(self, path: &Path) -> std::io::Result<()> {
        match self {
            Staged::Named(tmp) => tmp.persist(path).map(|_| ()).map_err(|e| e.error),
            #[cfg(target_os = "linux")]
            Staged::Linked(tmp) => std::fs::rename(&tmp, path).inspect_err(|_| {
                let _ = std::fs::remove_file(&tmp);
            }),
        }
    }

    fn discard(self) {
        #[cfg(target_os = "linux")]
        if let Staged::Linked(p) = self {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Writes `bytes` into an unnamed file in `dir`, flushes it and links it under a fresh hidden
/// name. `Ok(None)` when the file system cannot do this (fall back to a named file).
#[cfg(target_os = "linux")]
fn stage_unnamed(dir: &Path, bytes: &[u8]) -> std::io::Result<Option<PathBuf>> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    let Ok(mut file) = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_TMPFILE)
        .mode(0o644)
        .open(dir)
    else {
        return Ok(None);
    };
    file.write_all(bytes)?;
    file.sync_all()?;
    let source = CString::new(format!("/proc/self/fd/{}", file.as_raw_fd()))
        .map_err(std::io::Error::other)?;
    for attempt in 0..16u32 {
        let name = format!(
            ".phrit-{:x}-{:x}-{attempt}.tmp",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        );
        let target = dir.join(name);
        let c_target =
            CString::new(target.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
        // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
        let rc = unsafe {
            libc::linkat(
                libc::AT_FDCWD,
                source.as_ptr(),
                libc::AT_FDCWD,
                c_target.as_ptr(),
                libc::AT_SYMLINK_FOLLOW,
            )
        };
        if rc == 0 {
            return Ok(Some(target));
        }
        let err = std::io::Error::last_os_error();
        if err.kind() != std::io::ErrorKind::AlreadyExists {
            // /proc missing or linking refused: fall back to a named file.
            return Ok(None);
        }
    }
    Ok(None)
}

fn stage(dir: &Path, bytes: &[u8]) -> std::io::Result<Staged> {
    #[cfg(target_os = "linux")]
    if let Some(p) = stage_unnamed(dir, bytes)? {
        return Ok(Staged::Linked(p));
    }
    let mut tmp = tempfile::Builder::new()
        .prefix(".phrit-")
        .suffix(".tmp")
        .tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    finish(tmp.as_file())?;
    Ok(Staged::Named(tmp))
}

/// Writes several files so that each is atomic, and none is renamed into place unless all
/// of them were written out completely (the renames happen in the given order).
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> std::io::Result<()> {
    let mut staged: Vec<(Staged, &Path)> = Vec::with_capacity(files.len());
    for (path, bytes) in files {
        match stage(folder(path), bytes) {
            Ok(s) => staged.push((s, *path)),
            Err(e) => {
                for (s, _) in staged {
                    s.discard();
                }
                return Err(e);
            }
        }
    }
    let mut staged = staged.into_iter();
    while let Some((s, path)) = staged.next() {
        if let Err(e) = s.persist(path) {
            for (rest, _) in staged {
                rest.discard();
            }
            return Err(e);
        }
    }
    Ok(())
}

/// A file written as a stream and renamed into place only by [`AtomicFile::commit`]: until
/// then the data lives in a hidden temporary file in the destination's folder, removed if the
/// writer is dropped (an error, a cancelled job), so a reader never sees a partial file.
pub struct AtomicFile {
    path: PathBuf,
    out: std::io::BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Starts writing `path`.
    pub fn create(path: &Path) -> std::io::Result<AtomicFile> {
        let tmp = tempfile::Builder::new()
            .prefix(".phrit-")
            .suffix(".tmp")
            .tempfile_in(folder(path))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            out: std::io::BufWriter::with_capacity(1 << 20, tmp),
        })
    }

    /// Flushes the data to disk and renames the file over the destination.
    pub fn commit(self) -> std::io::Result<()> {
        let tmp = self.out.into_inner().map_err(|e| e.into_error())?;
        finish(tmp.as_file())?;
        tmp.persist(&self.path).map(|_| ()).map_err(|e| e.error)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

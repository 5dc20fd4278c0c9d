//! Files and directories that appear whole or not at all.
//!
//! A file is written to a temporary file in its own directory, flushed,
//! fsynced and renamed over the target, so a reader (or a process killed at
//! any moment) never sees a truncated file. A run directory is built under a
//! temporary name next to its final place and renamed at the end.
//!
//! The files of a directory that is not published yet need not wait for
//! the disk one by one: a [`Syncer`] fsyncs them on its own thread while
//! the next ones are computed, and the directory is published only after
//! [`Syncer::finish`]. A machine crash before that leaves an unpublished
//! directory whose files are written again.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// An I/O failure on a named path.
#[derive(Debug, thiserror::Error)]
#[error("{}: {what}: {source}", path.display())]
pub struct IoError {
    /// The file or directory.
    pub path: PathBuf,
    /// What was being done.
    pub what: &'static str,
    /// The underlying error.
    #[source]
    pub source: io::Error,
}

impl IoError {
    /// An error while doing `what` on `path`.
    pub fn new(path: &Path, what: &'static str, source: io::Error) -> Self {
        Self { path: path.to_path_buf(), what, source }
    }
}

/// Writes `path` atomically: `fill` writes the content into a buffered
/// temporary file next to it, which is then fsynced and renamed over `path`.
pub fn write_file<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    write_file_with(path, Durability::Synced, fill)
}

/// Name prefix of the temporary file an atomic write fills before renaming.
pub const TEMPORARY_PREFIX: &str = ".tmp-";

/// When an atomically written file reaches the disk. In every case it is
/// replaced atomically for every reader and survives the process being
/// killed at any moment; the durability is about a crash of the machine.
#[derive(Debug, Clone, Copy)]
pub enum Durability<'a> {
    /// The file and its directory are fsynced before the write returns.
    Synced,
    /// `syncer` fsyncs the file after it is renamed into place: only for a
    /// new file or one that may be written again, in a directory that is
    /// published after [`Syncer::finish`].
    Background(&'a Syncer),
    /// Not fsynced: a machine crash right after may lose the file.
    Unsynced,
}

/// [`write_file`] with the durability `durability`.
pub fn write_file_with<F>(path: &Path, durability: Durability, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let durable = matches!(durability, Durability::Synced);
    let dir = parent_dir(path);
    let mut builder = tempfile::Builder::new();
    builder.prefix(TEMPORARY_PREFIX);
    // Outputs are ordinary files (rw-r--r--), not the temporary file's rw-------.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    let temp = builder
        .tempfile_in(&dir)
        .map_err(|e| IoError::new(path, "cannot create a temporary file next to it", e))?;
    let (file, temp_path) = temp.into_parts();
    let mut writer = BufWriter::new(file);
    let written = fill(&mut writer)
        .and_then(|()| writer.flush())
        .and_then(|()| if durable { writer.get_ref().sync_all() } else { Ok(()) });
    written.map_err(|e| IoError::new(path, "cannot write", e))?;
    temp_path
        .persist(path)
        .map_err(|e| IoError::new(path, "cannot rename the temporary file to it", e.error))?;
    match durability {
        Durability::Synced => sync_dir(&dir),
        Durability::Background(syncer) => {
            let file = writer.into_inner().map_err(|e| IoError::new(path, "cannot write", e.into_error()))?;
            syncer.sync(path, file);
        }
        Durability::Unsynced => {}
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_bytes_with(path, Durability::Synced, bytes)
}

/// [`write_bytes`] with the durability `durability`.
pub fn write_bytes_with(path: &Path, durability: Durability, bytes: &[u8]) -> Result<(), IoError> {
    write_file_with(path, durability, |w| w.write_all(bytes))
}

/// Fsyncs files on a thread of its own, in the order they are handed
/// over, while the caller goes on writing; [`Syncer::finish`] waits for
/// them and then fsyncs their directories, so their names are durable too.
#[derive(Debug)]
pub struct Syncer {
    files: Option<mpsc::Sender<(PathBuf, File)>>,
    worker: Option<JoinHandle<Result<(), IoError>>>,
}

impl Syncer {
    /// A syncer with its thread started.
    pub fn new() -> Self {
        let (files, queue) = mpsc::channel::<(PathBuf, File)>();
        let worker = std::thread::spawn(move || {
            let mut dirs = BTreeSet::new();
            let mut first_error = None;
            for (path, file) in queue {
                // After a failure the rest are only drained: the caller
                // gets the first error and publishes nothing.
                if first_error.is_none() {
                    first_error = file.sync_all().err().map(|e| IoError::new(&path, "cannot fsync", e));
                    dirs.insert(parent_dir(&path));
                }
            }
            if let Some(e) = first_error {
                return Err(e);
            }
            for dir in &dirs {
                File::open(dir)
                    .and_then(|d| d.sync_all())
                    .map_err(|e| IoError::new(dir, "cannot fsync the directory", e))?;
            }
            Ok(())
        });
        Self { files: Some(files), worker: Some(worker) }
    }

    /// Queues `file`, already renamed to `path`, to be fsynced.
    fn sync(&self, path: &Path, file: File) {
        let files = self.files.as_ref().expect("a syncer takes files until it finishes");
        // The worker only stops taking files when `finish` drops the sender.
        files.send((path.to_path_buf(), file)).expect("the syncer's thread is running");
    }

    /// Waits until every file handed over and its directory are on disk:
    /// the first failure, naming its file.
    pub fn finish(mut self) -> Result<(), IoError> {
        self.wait()
    }

    fn wait(&mut self) -> Result<(), IoError> {
        self.files = None;
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Ok(()),
        }
    }
}

impl Default for Syncer {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Syncer {
    /// Waits for the thread, so that no file is fsynced after the caller
    /// has moved on (an error then is the caller's to ignore: it did not
    /// finish).
    fn drop(&mut self) {
        if self.worker.is_some() && !std::thread::panicking() {
            let _ = self.wait();
        }
    }
}

/// The directory holding `path` (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Best-effort fsync of a directory, so a rename in it is durable.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// `dir.<suffix>` next to `dir` (e.g. `runs/a.partial` for `runs/a`).
pub fn sibling(dir: &Path, suffix: &str) -> PathBuf {
    let mut name = dir.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "run".into());
    name.push(".");
    name.push(suffix);
    parent_dir(dir).join(name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    #[test]
    fn failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_bytes(&path, b"old").unwrap();
        let err = write_file(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn background_writes_are_whole_once_the_syncer_finishes() {
        let dir = tempfile::tempdir().unwrap();
        let syncer = Syncer::new();
        let paths: Vec<_> = (0..8).map(|k| dir.path().join(format!("f{k}"))).collect();
        for (k, path) in paths.iter().enumerate() {
            write_bytes_with(path, Durability::Background(&syncer), &vec![k as u8; 1000 * k]).unwrap();
        }
        syncer.finish().unwrap();
        for (k, path) in paths.iter().enumerate() {
            assert_eq!(fs::read(path).unwrap(), vec![k as u8; 1000 * k]);
        }
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), paths.len(), "no temporary left");
    }

    #[cfg(unix)]
    #[test]
    fn a_failed_background_fsync_is_reported_with_its_file() {
        // fsync of a pipe fails (EINVAL): the syncer must say so, not drop it.
        let (_reader, writer) = io::pipe().unwrap();
        let pipe = File::from(std::os::fd::OwnedFd::from(writer));
        let syncer = Syncer::new();
        syncer.sync(Path::new("runs/a.partial/summary.json"), pipe);
        let e = syncer.finish().unwrap_err();
        assert_eq!(e.path, Path::new("runs/a.partial/summary.json"));
        assert!(e.to_string().contains("cannot fsync"), "{e}");
    }
}

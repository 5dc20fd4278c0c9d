//! Directories phasemp makes, and the only ones it removes: the marker
//! that says which command made one, the lock of the process writing
//! one, and the checks made before anything is removed or replaced.
//!
//! Every output directory (a run, its `.partial` working directory, a
//! `fit` or `plan` output, a sweep) holds `phasemp.json`, written when
//! phasemp creates it: `{"made_by": "phasemp optimize", "id": ...}`. A
//! directory is created whole under a temporary name, with its marker and
//! its lock, and renamed into place, so no other process ever sees one of
//! them without the other. `--force`, a stale `.partial` and a stale
//! `.old` are removed only when they hold the marker of the command at
//! hand (or are empty); anything else is refused, naming the path.
//!
//! A lock is a file holding the pid of its process and an advisory lock
//! (`flock`) on it, which the kernel drops when the process ends, however
//! it ends: a lock file that no process holds is a run that is gone,
//! whatever pid it names.

use crate::atomic::{self, Durability, IoError};
use crate::error::Error;
use serde::{Deserialize, Serialize};
use std::fs::{self, File};
use std::path::{Path, PathBuf};

/// The marker file of a directory phasemp made.
pub const MARKER: &str = "phasemp.json";

/// The lock file of a run's (or a `fit`'s, a `plan`'s) working directory.
pub const LOCK: &str = "run.lock";

/// The commands that make directories.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Maker {
    /// `phasemp optimize` (and a sweep's cases): a run and its `.partial`.
    Optimize,
    /// `phasemp fit`.
    Fit,
    /// `phasemp plan`.
    Plan,
    /// `phasemp sweep`: the sweep's directory.
    Sweep,
}

impl Maker {
    const ALL: [Maker; 4] = [Maker::Optimize, Maker::Fit, Maker::Plan, Maker::Sweep];

    /// The command, as the marker names it.
    pub fn command(self) -> &'static str {
        match self {
            Maker::Optimize => "phasemp optimize",
            Maker::Fit => "phasemp fit",
            Maker::Plan => "phasemp plan",
            Maker::Sweep => "phasemp sweep",
        }
    }

    fn of(command: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.command() == command)
    }
}

/// `phasemp.json`: what made the directory, an id of what it was made
/// from, and, while a run can be resumed, the digests of the checkpoints
/// it wrote last (the one in place and the one before, so that a process
/// killed between writing the two files leaves a pair that matches).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// The command, e.g. `phasemp optimize`.
    pub made_by: String,
    /// FNV-1a of the command and of what it was made from (the config's
    /// text, the demonstration's digest), 16 hex digits: the same for the
    /// same experiment wherever it runs.
    pub id: String,
    /// Working directories of runs: FNV-1a digests of the last
    /// `checkpoint.json`s written, oldest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checkpoints: Vec<String>,
}

impl Marker {
    /// The marker of `maker` for a directory made from `inputs`.
    pub fn new(maker: Maker, inputs: &[&[u8]]) -> Self {
        let mut id = crate::digest::digest(maker.command().as_bytes());
        for input in inputs {
            id = continue_digest(&id, &[0]);
            id = continue_digest(&id, input);
        }
        Self { made_by: maker.command().into(), id, checkpoints: Vec::new() }
    }

    /// The command that made the directory, if it is one phasemp has.
    pub fn maker(&self) -> Option<Maker> {
        Maker::of(&self.made_by)
    }

    /// The marker of `dir`, `None` when it has none.
    pub fn read(dir: &Path) -> Result<Option<Self>, Error> {
        let path = dir.join(MARKER);
        match crate::input::read_text(&path) {
            Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
                Error::run_file(
                    &path,
                    format!("not a marker phasemp wrote ({e}); phasemp will not touch {}", dir.display()),
                )
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(IoError::new(&path, "cannot read the directory's marker", e).into()),
        }
    }

    /// Writes the marker into `dir`, atomically.
    pub fn write(&self, dir: &Path, durability: Durability) -> Result<(), Error> {
        let mut json = serde_json::to_string(self).expect("markers serialize");
        json.push('\n');
        Ok(atomic::write_bytes_with(&dir.join(MARKER), durability, json.as_bytes())?)
    }
}

/// FNV-1a continued from the state `hex` over `bytes`, as 16 hex digits.
fn continue_digest(hex: &str, bytes: &[u8]) -> String {
    let mut h = u64::from_str_radix(hex, 16).unwrap_or(0xcbf2_9ce4_8422_2325);
    for b in bytes {
        h = (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// What is at a path phasemp may write.
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    /// Nothing.
    Absent,
    /// A file (or anything else that is not a directory).
    File,
    /// An empty directory: nothing to lose.
    Empty,
    /// A directory with the marker of this command.
    Made(Maker),
    /// A directory without a marker phasemp wrote; what it holds, to
    /// show the user.
    Foreign(String),
}

/// What `dir` is.
pub fn inspect(dir: &Path) -> Result<Found, Error> {
    let meta = match fs::symlink_metadata(dir) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Found::Absent),
        Err(e) => return Err(IoError::new(dir, "cannot look at", e).into()),
    };
    if !meta.is_dir() {
        return Ok(Found::File);
    }
    let mut entries: Vec<String> = fs::read_dir(dir)
        .map_err(|e| IoError::new(dir, "cannot list the directory", e))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if entries.is_empty() {
        return Ok(Found::Empty);
    }
    let marker = match Marker::read(dir) {
        Ok(marker) => marker,
        Err(Error::RunFile { .. }) => {
            return Ok(Found::Foreign(format!("its {MARKER} is not a marker phasemp wrote")));
        }
        Err(e) => return Err(e),
    };
    if let Some(maker) = marker.as_ref().and_then(Marker::maker) {
        return Ok(Found::Made(maker));
    }
    if let Some(marker) = marker {
        return Ok(Found::Foreign(format!("its {MARKER} names {:?}, no phasemp command", marker.made_by)));
    }
    entries.sort();
    let shown = entries.iter().take(5).cloned().collect::<Vec<_>>().join(", ");
    let more = if entries.len() > 5 { format!(" and {} more", entries.len() - 5) } else { String::new() };
    Ok(Found::Foreign(format!("it has no {MARKER}; it holds {shown}{more}")))
}

/// What a user can do with a directory phasemp will not remove.
fn by_hand(dir: &Path) -> String {
    format!(
        "phasemp removes only directories it made, which hold {MARKER}; if {} is one you no longer need (a \
         phasemp release that writes no {MARKER} leaves its runs without one), remove it yourself (rm -r {}), \
         or choose another output",
        dir.display(),
        dir.display()
    )
}

/// Whether `out` may be written by `maker`: it must not exist, unless
/// `replace`, and then only as an empty directory or one `maker` made
/// that holds none of the command's `inputs` (config, demonstration,
/// model). Anything else is a usage error that names what is there;
/// nothing is deleted.
pub fn check_output(out: &Path, replace: bool, maker: Maker, inputs: &[PathBuf]) -> Result<(), Error> {
    let found = inspect(out)?;
    if found == Found::Absent {
        return Ok(());
    }
    if !replace {
        return Err(Error::Usage(format!("{} already exists (pass --force to replace it)", out.display())));
    }
    let inside = fs::canonicalize(out).ok();
    if let Some(input) = inputs.iter().filter(|_| found != Found::File).find(|i| {
        let input = fs::canonicalize(i).ok();
        matches!((&input, &inside), (Some(i), Some(o)) if i.starts_with(o))
    }) {
        return Err(Error::Usage(format!(
            "{} holds {}, an input of this run; choose another output directory",
            out.display(),
            input.display()
        )));
    }
    match found {
        Found::Empty => Ok(()),
        Found::Made(m) if m == maker => Ok(()),
        Found::Made(m) => Err(Error::Usage(format!(
            "{} was made by {}, not by {}; --force only replaces what the same command made: choose another output",
            out.display(),
            m.command(),
            maker.command()
        ))),
        Found::Foreign(what) => Err(Error::Usage(format!(
            "{} is not a phasemp output directory ({what}); {}",
            out.display(),
            by_hand(out)
        ))),
        Found::File => Err(Error::Usage(format!(
            "{} is a file, not a phasemp output directory; --force only replaces directories phasemp made",
            out.display()
        ))),
        Found::Absent => Ok(()),
    }
}

/// Removes `dir` if it is phasemp's (it holds a marker, of `maker` when
/// given) or empty; refuses anything else, naming it and `why` it is in
/// the way.
pub fn remove_made(dir: &Path, maker: Option<Maker>, why: &str) -> Result<(), Error> {
    let refuse = |what: String| {
        Err(Error::Usage(format!("{} is in the way ({why}) and {what}; {}", dir.display(), by_hand(dir))))
    };
    match inspect(dir)? {
        Found::Absent => Ok(()),
        Found::Empty => {
            fs::remove_dir(dir).map_err(|e| IoError::new(dir, "cannot remove the empty directory", e).into())
        }
        Found::Made(m) if maker.is_none_or(|want| want == m) => {
            fs::remove_dir_all(dir).map_err(|e| IoError::new(dir, "cannot remove", e).into())
        }
        Found::Made(m) => refuse(format!("was made by {}", m.command())),
        Found::File => refuse("is a file".into()),
        Found::Foreign(what) => refuse(format!("is not a directory phasemp made ({what})")),
    }
}

/// Who holds a lock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Holder {
    /// No lock file.
    Nobody,
    /// A running process (its pid, as the file names it).
    Live(Option<u32>),
    /// A lock file no process holds: the one that wrote it is gone (the
    /// pid it names, if any, may since be another process's).
    Gone(Option<u32>),
}

impl Holder {
    /// The lock of `dir/name`, as it stands.
    pub fn of(dir: &Path, name: &str) -> Result<Self, Error> {
        let path = dir.join(name);
        let file = match File::open(&path) {
            Ok(file) => file,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Holder::Nobody),
            Err(e) => return Err(IoError::new(&path, "cannot open the lock", e).into()),
        };
        let pid = named_pid(&path);
        // A shared lock, released at once, only to see whether anyone holds it.
        Ok(if try_lock(&file, false) { Holder::Gone(pid) } else { Holder::Live(pid) })
    }

    /// `the lock of a run that is gone (...)`, for messages.
    pub fn describe(self, dir: &Path, name: &str) -> String {
        let path = dir.join(name).display().to_string();
        match self {
            Holder::Nobody => "no lock".into(),
            Holder::Live(Some(pid)) => format!("the lock of running process {pid}"),
            Holder::Live(None) => "the lock of a running process".into(),
            Holder::Gone(Some(pid)) => format!(
                "a stale lock: {path} names pid {pid}, which no longer holds it (the process that wrote it is gone)"
            ),
            Holder::Gone(None) => format!("a stale lock: {path} is held by no process"),
        }
    }
}

/// The pid a lock file names.
fn named_pid(path: &Path) -> Option<u32> {
    crate::input::read_text(path).ok()?.trim().parse().ok()
}

/// A lock held by this process: removed, and released, when dropped.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
    _file: File,
}

impl Lock {
    /// Takes the lock `dir/name` (a lock no process holds is taken over),
    /// or returns the holder when a live process has it.
    pub fn take(dir: &Path, name: &str) -> Result<Result<Self, Holder>, Error> {
        let path = dir.join(name);
        for _ in 0..3 {
            let file = fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| IoError::new(&path, "cannot create the lock", e))?;
            if !try_lock(&file, true) {
                return Ok(Err(Holder::Live(named_pid(&path))));
            }
            // The holder may have removed the file between our open and
            // our lock: then ours is a lock on nothing, and we try again.
            if !same_file(&file, &path) {
                continue;
            }
            file.set_len(0).map_err(|e| IoError::new(&path, "cannot write the lock", e))?;
            std::io::Write::write_all(&mut &file, format!("{}\n", std::process::id()).as_bytes())
                .map_err(|e| IoError::new(&path, "cannot write the lock", e))?;
            return Ok(Ok(Self { path, _file: file }));
        }
        Err(Error::Usage(format!("{}: another process keeps taking and removing the lock", path.display())))
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Removed while still held, so nobody takes a file about to go.
        let _ = fs::remove_file(&self.path);
    }
}

/// Tries to lock `file` (exclusively or shared) without waiting; a shared
/// lock is released at once (it only probes).
#[cfg(unix)]
fn try_lock(file: &File, exclusive: bool) -> bool {
    use std::os::fd::AsRawFd;
    let kind = if exclusive { libc::LOCK_EX } else { libc::LOCK_SH };
    // SAFETY: flock on a file descriptor this `File` owns.
    let locked = unsafe { libc::flock(file.as_raw_fd(), kind | libc::LOCK_NB) } == 0;
    if locked && !exclusive {
        // SAFETY: as above.
        unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_UN) };
    }
    locked
}

/// Without `flock`, every lock file is taken to be held (never taking a
/// live one over; a stale one is removed by hand).
#[cfg(not(unix))]
fn try_lock(_file: &File, _exclusive: bool) -> bool {
    false
}

/// Whether `path` still names the open `file`.
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// Creates the directory `dir` whole with `marker` and the lock `lock`
/// taken: built under a temporary name beside it and renamed into place,
/// so nobody sees the one without the other. A directory that appears at
/// `dir` meanwhile is another process's: the error says so.
pub fn create(dir: &Path, marker: &Marker, lock: &str) -> Result<Lock, Error> {
    let mut taken = build(dir, marker, Some(lock))?
        .ok_or_else(|| Error::Usage(format!("{}: its lock could not be taken", dir.display())))?;
    taken.path = dir.join(lock);
    Ok(taken)
}

/// [`create`] without a lock.
pub fn create_unlocked(dir: &Path, marker: &Marker) -> Result<(), Error> {
    build(dir, marker, None).map(drop)
}

fn build(dir: &Path, marker: &Marker, lock: Option<&str>) -> Result<Option<Lock>, Error> {
    let parent = atomic::parent_dir(dir);
    fs::create_dir_all(&parent)
        .map_err(|e| IoError::new(&parent, "cannot create the output directory", e))?;
    let staging = staging_dir(&parent, dir)?;
    let built = marker.write(&staging, Durability::Synced).and_then(|()| match lock {
        Some(name) => Lock::take(&staging, name)?
            .map(Some)
            .map_err(|_| Error::Usage(format!("{}: another process holds its lock", staging.display()))),
        None => Ok(None),
    });
    let lock = match built {
        Ok(lock) => lock,
        Err(e) => {
            let _ = fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    if let Err(e) = fs::rename(&staging, dir) {
        drop(lock);
        let _ = fs::remove_dir_all(&staging);
        let taken = matches!(e.raw_os_error(), Some(libc::EEXIST) | Some(libc::ENOTEMPTY)) || dir.exists();
        if taken {
            return Err(Error::Usage(format!(
                "another {} is starting in {}: wait for it to finish, or choose another output",
                match marker.maker() {
                    Some(Maker::Sweep) => "sweep",
                    Some(Maker::Optimize) => "run",
                    _ => "phasemp command",
                },
                dir.display()
            )));
        }
        return Err(IoError::new(dir, "cannot create", e).into());
    }
    if let Ok(d) = File::open(&parent) {
        let _ = d.sync_all();
    }
    Ok(lock)
}

/// A new empty directory in `parent`, named for `dir` and this process.
fn staging_dir(parent: &Path, dir: &Path) -> Result<PathBuf, Error> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    for attempt in 0..100u32 {
        let staging =
            parent.join(format!("{}{name}-{}-{attempt}", atomic::TEMPORARY_PREFIX, std::process::id()));
        match fs::create_dir(&staging) {
            Ok(()) => return Ok(staging),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(IoError::new(&staging, "cannot create a directory beside the output", e).into());
            }
        }
    }
    Err(Error::Usage(format!("{}: cannot find a free temporary name beside it", dir.display())))
}

/// Clears the unfinished working directory `work` of a `fit` or `plan`
/// (`maker`) before a new one is made: an empty one, or one `maker` made
/// whose process is gone. One being written is refused, and so is
/// anything phasemp did not make.
pub fn clear_unfinished(work: &Path, maker: Maker) -> Result<(), Error> {
    if let Found::Made(m) = inspect(work)?
        && m == maker
        && let Holder::Live(pid) = Holder::of(work, LOCK)?
    {
        return Err(Error::Usage(format!(
            "another {} is writing {}{}: wait for it to finish",
            maker.command(),
            work.display(),
            pid.map_or(String::new(), |p| format!(" (pid {p})"))
        )));
    }
    remove_made(work, Some(maker), "the working directory of this output")
}

/// Moves the finished directory `work` to `target`. With `replace`, an
/// existing `target` (checked by [`check_output`]) is moved aside to
/// `target.old` and removed after the move; a `target.old` left by a
/// killed process is removed first if phasemp made it, and refused if not.
pub fn publish(work: &Path, target: &Path, replace: bool) -> Result<(), Error> {
    let old = (replace && target.exists()).then(|| atomic::sibling(target, "old"));
    if let Some(old) = &old {
        remove_made(old, None, "phasemp moves the directory it replaces there")?;
        fs::rename(target, old)
            .map_err(|e| IoError::new(target, "cannot move the old run directory aside", e))?;
    }
    fs::rename(work, target)
        .map_err(|e| IoError::new(target, "cannot move the finished directory here", e))?;
    if let Ok(d) = File::open(atomic::parent_dir(target)) {
        let _ = d.sync_all();
    }
    if let Some(old) = old {
        fs::remove_dir_all(&old).map_err(|e| IoError::new(&old, "cannot remove the old directory", e))?;
    }
    Ok(())
}

/// Checks before any work that `target.old` is not in the way of
/// replacing `target` (see [`publish`]).
pub fn check_old(target: &Path, replace: bool) -> Result<(), Error> {
    let old = atomic::sibling(target, "old");
    if !replace || !target.exists() {
        return Ok(());
    }
    match inspect(&old)? {
        Found::Absent | Found::Empty | Found::Made(_) => Ok(()),
        Found::File => Err(Error::Usage(format!(
            "{} is a file in the way (phasemp moves the directory it replaces there); move or remove it",
            old.display()
        ))),
        Found::Foreign(what) => Err(Error::Usage(format!(
            "{} is in the way (phasemp moves the directory it replaces there) and is not a directory phasemp made ({what}); {}",
            old.display(),
            by_hand(&old)
        ))),
    }
}

/// Opens the directory `dir` that `maker` writes into without replacing
/// it (a sweep's): created with `marker` if absent, taken as it is if
/// empty (the marker is added) or `maker` made it; the lock `lock` taken
/// when given. Anything else is refused.
pub fn open(dir: &Path, marker: &Marker, lock: Option<&str>) -> Result<Option<Lock>, Error> {
    let Some(maker) = marker.maker() else {
        return Err(Error::Usage(format!("{}: {:?} is no phasemp command", dir.display(), marker.made_by)));
    };
    for _ in 0..2 {
        match inspect(dir)? {
            Found::Absent => {
                let made = match lock {
                    Some(name) => create(dir, marker, name).map(Some),
                    None => create_unlocked(dir, marker).map(|()| None),
                };
                match made {
                    // Another process made it meanwhile: look again.
                    Err(Error::Usage(_)) if dir.exists() => continue,
                    made => return made,
                }
            }
            Found::Empty => marker.write(dir, Durability::Synced)?,
            Found::Made(m) if m == maker => {}
            Found::Made(m) => {
                return Err(Error::Usage(format!(
                    "{} was made by {}, not by {}; choose another output",
                    dir.display(),
                    m.command(),
                    maker.command()
                )));
            }
            Found::File => return Err(Error::Usage(format!("{} is a file, not a directory", dir.display()))),
            Found::Foreign(what) => {
                return Err(Error::Usage(format!(
                    "{} is not a directory {} made ({what}); choose another output",
                    dir.display(),
                    maker.command()
                )));
            }
        }
        let Some(name) = lock else { return Ok(None) };
        return match Lock::take(dir, name)? {
            Ok(lock) => Ok(Some(lock)),
            Err(holder) => Err(Error::Usage(format!(
                "another {} is running in {}{}: wait for it to finish",
                match maker {
                    Maker::Sweep => "sweep",
                    _ => maker.command(),
                },
                dir.display(),
                match holder {
                    Holder::Live(Some(pid)) => format!(" (pid {pid})"),
                    _ => String::new(),
                }
            ))),
        };
    }
    Err(Error::Usage(format!("another process keeps creating and removing {}", dir.display())))
}

/// The digest a run's marker records for a checkpoint file of `bytes`.
fn checkpoint_digest(bytes: &[u8]) -> String {
    crate::digest::digest(bytes)
}

/// Records in the marker of the run directory `work` that the checkpoint
/// about to be written there is `bytes` (keeping the one in place, which
/// stays valid until the new one replaces it).
pub fn record_checkpoint(work: &Path, bytes: &[u8], durability: Durability) -> Result<(), Error> {
    let path = work.join(MARKER);
    let mut marker =
        Marker::read(work)?.ok_or_else(|| Error::run_file(&path, "missing: the run's marker is gone"))?;
    let digest = checkpoint_digest(bytes);
    if marker.checkpoints.last() == Some(&digest) {
        return Ok(());
    }
    let keep = marker.checkpoints.pop();
    marker.checkpoints = keep.into_iter().chain([digest]).collect();
    marker.write(work, durability)
}

/// An error unless the checkpoint file `path` (of `bytes`) is one the run
/// in `work` wrote, as its marker records.
pub fn verify_checkpoint(work: &Path, path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let marker = Marker::read(work)?;
    let digest = checkpoint_digest(bytes);
    if marker.is_some_and(|m| m.checkpoints.contains(&digest)) {
        return Ok(());
    }
    Err(Error::run_file(
        path,
        format!(
            "is not the checkpoint this run wrote (its digest {digest} is not among those {} records): it was \
             edited or replaced, so the run cannot be resumed from it; start a new run (--force)",
            work.join(MARKER).display()
        ),
    ))
}

/// Drops the checkpoint digests from the marker of the published run
/// directory `dir`: a finished run is not resumed, and its marker is then
/// the same wherever it ran. Not fsynced: after a machine crash the
/// marker may still list them, which is as valid.
pub fn seal(dir: &Path) -> Result<(), Error> {
    match Marker::read(dir)? {
        Some(mut marker) if !marker.checkpoints.is_empty() => {
            marker.checkpoints.clear();
            marker.write(dir, Durability::Unsynced)
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_is_created_whole_and_a_second_creation_is_refused() {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("r.partial");
        let marker = Marker::new(Maker::Optimize, &[b"config"]);
        let lock = create(&dir, &marker, LOCK).unwrap();
        assert_eq!(Marker::read(&dir).unwrap().unwrap(), marker);
        assert_eq!(inspect(&dir).unwrap(), Found::Made(Maker::Optimize));
        assert!(
            matches!(Holder::of(&dir, LOCK).unwrap(), Holder::Live(Some(pid)) if pid == std::process::id())
        );
        let e = create(&dir, &marker, LOCK).unwrap_err().to_string();
        assert!(e.contains("another run is starting in"), "{e}");
        drop(lock);
        assert_eq!(Holder::of(&dir, LOCK).unwrap(), Holder::Nobody);
        // Nothing left beside it.
        assert_eq!(fs::read_dir(t.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_lock_file_nobody_holds_is_gone_whatever_pid_it_names() {
        let t = tempfile::tempdir().unwrap();
        fs::write(t.path().join(LOCK), "1\n").unwrap();
        assert_eq!(Holder::of(t.path(), LOCK).unwrap(), Holder::Gone(Some(1)));
        let lock = Lock::take(t.path(), LOCK).unwrap().unwrap();
        assert_eq!(named_pid(&t.path().join(LOCK)), Some(std::process::id()));
        assert!(Lock::take(t.path(), LOCK).unwrap().is_err(), "a held lock is not taken twice");
        drop(lock);
        assert!(!t.path().join(LOCK).exists());
    }

    #[test]
    fn only_what_phasemp_made_is_removed() {
        let t = tempfile::tempdir().unwrap();
        let mine = t.path().join("mine");
        fs::create_dir(&mine).unwrap();
        fs::write(mine.join(MARKER), "{}").unwrap();
        let e = remove_made(&mine, None, "test").unwrap_err().to_string();
        assert!(e.contains("is not a marker phasemp wrote"), "{e}");
        fs::write(mine.join(MARKER), r#"{"made_by":"phasemp fit","id":"0"}"#).unwrap();
        assert!(remove_made(&mine, Some(Maker::Plan), "test").is_err());
        remove_made(&mine, Some(Maker::Fit), "test").unwrap();
        assert!(!mine.exists());
    }

    #[test]
    fn publish_replaces_only_when_asked_and_never_a_users_old_directory() {
        let t = tempfile::tempdir().unwrap();
        let (work, target) = (t.path().join("w"), t.path().join("t"));
        for dir in [&work, &target] {
            fs::create_dir(dir).unwrap();
            Marker::new(Maker::Fit, &[]).write(dir, Durability::Unsynced).unwrap();
        }
        fs::write(work.join("new"), "1").unwrap();
        fs::write(target.join("old"), "0").unwrap();
        assert!(publish(&work, &target, false).is_err());
        let old = atomic::sibling(&target, "old");
        fs::create_dir(&old).unwrap();
        fs::write(old.join("mine"), "k").unwrap();
        let e = publish(&work, &target, true).unwrap_err().to_string();
        assert!(e.contains("t.old is in the way"), "{e}");
        assert!(old.join("mine").is_file() && target.join("old").is_file() && work.join("new").is_file());
        fs::remove_dir_all(&old).unwrap();
        publish(&work, &target, true).unwrap();
        assert!(target.join("new").exists() && !target.join("old").exists());
        assert!(!work.exists() && !old.exists());
    }

    #[test]
    fn a_checkpoint_is_trusted_only_as_recorded() {
        let t = tempfile::tempdir().unwrap();
        Marker::new(Maker::Optimize, &[]).write(t.path(), Durability::Unsynced).unwrap();
        let file = t.path().join("checkpoint.json");
        assert!(verify_checkpoint(t.path(), &file, b"a").is_err());
        record_checkpoint(t.path(), b"a", Durability::Unsynced).unwrap();
        record_checkpoint(t.path(), b"b", Durability::Unsynced).unwrap();
        verify_checkpoint(t.path(), &file, b"a").unwrap();
        verify_checkpoint(t.path(), &file, b"b").unwrap();
        record_checkpoint(t.path(), b"c", Durability::Unsynced).unwrap();
        assert!(verify_checkpoint(t.path(), &file, b"a").is_err(), "only the last two are kept");
        seal(t.path()).unwrap();
        assert!(Marker::read(t.path()).unwrap().unwrap().checkpoints.is_empty());
    }
}

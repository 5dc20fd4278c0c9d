//! The files a user names, read whole: only regular files, of a bounded
//! size.
//!
//! A FIFO blocks its reader until a writer comes, and a device such as
//! `/dev/zero` never ends, so neither is read. The path is opened without
//! blocking (`O_NONBLOCK`, which does not change how a regular file reads)
//! and the opened file's own metadata (`fstat`, so that nothing can take
//! the path's place between the check and the read) must say a regular
//! file of at most the limit; a file that grows while it is read stops at
//! the limit too.

use std::fs::{File, FileType, OpenOptions};
use std::io::{self, Read};
use std::path::Path;

/// Largest text file read: configs, sweep files, arm models, a run's JSON,
/// JSON lines and CSV tables. They are parsed whole, into several times
/// their size in memory; the largest phasemp writes, a run's
/// `records.jsonl`, takes 0.2-2 kB an iteration in the shipped experiments,
/// so this holds over 100000 iterations.
pub const TEXT_LIMIT: u64 = 256 << 20;

/// Largest trajectory file read (MCAP, CSV): read whole into memory, and a
/// recording may hold other topics beside the joint angles (a 6000-sample
/// trajectory takes about 1 MB).
pub const RECORDING_LIMIT: u64 = 4 << 30;

/// The bytes of the regular file `path`, if it holds at most `limit` bytes.
/// Anything else is an error saying what the path is (a FIFO, a device, a
/// directory, a socket) or how large; the caller names the path.
pub fn read_regular(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let file = open_nonblocking(path)?;
    let metadata = file.metadata()?;
    if !metadata.is_file() {
        return Err(not_regular(metadata.file_type()));
    }
    if metadata.len() > limit {
        return Err(too_large(metadata.len(), limit));
    }
    let mut bytes = Vec::with_capacity(metadata.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64, limit));
    }
    Ok(bytes)
}

/// [`read_regular`] of a UTF-8 text file of at most [`TEXT_LIMIT`] bytes.
pub fn read_text(path: impl AsRef<Path>) -> io::Result<String> {
    String::from_utf8(read_regular(path.as_ref(), TEXT_LIMIT)?)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "not UTF-8 text"))
}

#[cfg(unix)]
fn open_nonblocking(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(|e| {
        // A socket cannot be opened at all (ENXIO, "no such device or
        // address"): say what it is instead.
        match std::fs::metadata(path) {
            Ok(m) if e.raw_os_error() == Some(libc::ENXIO) && !m.is_file() => not_regular(m.file_type()),
            _ => e,
        }
    })
}

#[cfg(not(unix))]
fn open_nonblocking(path: &Path) -> io::Result<File> {
    OpenOptions::new().read(true).open(path)
}

fn not_regular(kind: FileType) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, format!("{}, not a regular file", describe(kind)))
}

fn too_large(size: u64, limit: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!("{size} bytes, more than the {limit} bytes read from a file of this kind"),
    )
}

/// What a file that is not a regular file is.
fn describe(kind: FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if kind.is_char_device() {
            return "a character device";
        }
        if kind.is_block_device() {
            return "a block device";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    if kind.is_dir() { "a directory" } else { "a special file" }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_file_is_read_up_to_its_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        std::fs::write(&path, b"12345").unwrap();
        assert_eq!(read_regular(&path, 5).unwrap(), b"12345");
        let e = read_regular(&path, 4).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert_eq!(e.to_string(), "5 bytes, more than the 4 bytes read from a file of this kind");
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert_eq!(read_text(&path).unwrap_err().to_string(), "not UTF-8 text");
    }

    #[cfg(unix)]
    #[test]
    fn anything_but_a_regular_file_is_refused_by_what_it_is() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let socket = dir.path().join("socket");
        let _listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
        for (path, what) in [
            (fifo.as_path(), "a FIFO (named pipe), not a regular file"),
            (Path::new("/dev/zero"), "a character device, not a regular file"),
            (dir.path(), "a directory, not a regular file"),
            (socket.as_path(), "a socket, not a regular file"),
        ] {
            let e = read_regular(path, TEXT_LIMIT).unwrap_err();
            assert_eq!((e.kind(), e.to_string().as_str()), (io::ErrorKind::InvalidInput, what), "{path:?}");
        }
    }
}

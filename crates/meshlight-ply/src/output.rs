//! Where an output file's bytes go, for every writer of the project (PLY
//! files here, images in the pipeline, the viewer's screenshots): never
//! destroying what the path names.
//!
//! - A path that is, or links to, something other than a regular file (a
//!   character device such as the terminal behind `/dev/stdout`, a FIFO, a
//!   socket) is written straight through: no temporary file, no rename.
//! - A symbolic link keeps being one: the file it ends at (followed link by
//!   link, so a link to a file not made yet works too) is written atomically
//!   beside that target and renamed there.
//! - Anything else gets a temporary file beside the path, synced, then
//!   renamed into place, so a failed write never leaves half a file and
//!   never touches the old one.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// How many links are followed before the path is given up on (a loop).
const MAX_LINKS: usize = 40;

/// Which step of writing an output failed.
#[derive(Debug)]
pub enum OutputStep {
    /// Following the path's symbolic links.
    Resolve,
    /// Creating the temporary file, or opening the device.
    Create,
    /// Writing or syncing the bytes.
    Write,
    /// Renaming the temporary file into place.
    Rename,
}

/// A failed output: the step, the file it was on (the temporary file for
/// [`OutputStep::Create`] and [`OutputStep::Write`] when there is one) and
/// why.
#[derive(Debug)]
pub struct OutputError<E> {
    /// The step that failed.
    pub step: OutputStep,
    /// The file the step was on.
    pub path: PathBuf,
    /// What went wrong: the producer's own error, or an I/O error.
    pub source: OutputSource<E>,
}

/// Why an output failed.
#[derive(Debug)]
pub enum OutputSource<E> {
    /// The producer of the bytes failed.
    Produce(E),
    /// The file system did.
    Io(io::Error),
}

/// Where [`write_output`] puts the bytes of `path`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// Straight into this existing file that is not a regular one.
    Through(PathBuf),
    /// Atomically, as this regular file (the end of the path's links).
    Replace(PathBuf),
}

/// Decides where the bytes for `path` go (see the module's rules).
///
/// # Errors
/// When a link cannot be read, or there are more than 40 in a row.
pub fn destination(path: &Path) -> io::Result<Destination> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a directory",
        )),
        // Opened by its own name: `/dev/stdout` reaches the process's real
        // stdout through its magic link, which no path spells.
        Ok(m) if !m.is_file() => Ok(Destination::Through(path.to_path_buf())),
        Ok(_) if std::fs::symlink_metadata(path)?.file_type().is_symlink() => {
            Ok(Destination::Replace(std::fs::canonicalize(path)?))
        }
        Ok(_) => Ok(Destination::Replace(path.to_path_buf())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => dangling(path),
        Err(e) => Err(e),
    }
}

/// Where a path that names nothing yet ends: itself, or the end of its
/// chain of links (the file the last one names, made by the write).
fn dangling(path: &Path) -> io::Result<Destination> {
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&at)?;
                at = match at.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            Ok(_) => return Ok(Destination::Replace(at)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Destination::Replace(at)),
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// Writes the bytes `produce` makes to `path` by the module's rules.
///
/// # Errors
/// [`OutputError`] with the failed step; a temporary file is removed.
pub fn write_output<E>(
    path: &Path,
    produce: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), OutputError<E>> {
    fn fail<E>(step: OutputStep, path: &Path, source: OutputSource<E>) -> OutputError<E> {
        OutputError {
            step,
            path: path.to_path_buf(),
            source,
        }
    }
    fn io_at<E>(step: OutputStep, path: &Path) -> impl FnOnce(io::Error) -> OutputError<E> + '_ {
        move |e| fail(step, path, OutputSource::Io(e))
    }
    match destination(path).map_err(io_at(OutputStep::Resolve, path))? {
        Destination::Through(device) => {
            let file = OpenOptions::new()
                .write(true)
                .open(&device)
                .map_err(io_at(OutputStep::Create, &device))?;
            let mut out = BufWriter::with_capacity(1 << 20, file);
            produce(&mut out)
                .map_err(|e| fail(OutputStep::Write, &device, OutputSource::Produce(e)))?;
            out.flush().map_err(io_at(OutputStep::Write, &device))
        }
        Destination::Replace(target) => {
            let tmp = Temp::beside(&target);
            let file = OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp.0)
                .map_err(io_at(OutputStep::Create, &tmp.0))?;
            let mut out = BufWriter::with_capacity(1 << 20, file);
            produce(&mut out)
                .map_err(|e| fail(OutputStep::Write, &tmp.0, OutputSource::Produce(e)))?;
            {
                // Flushed, synced and closed before the rename.
                let file = out.into_inner().map_err(|e| {
                    fail(OutputStep::Write, &tmp.0, OutputSource::Io(e.into_error()))
                })?;
                file.sync_all().map_err(io_at(OutputStep::Write, &tmp.0))?;
            }
            std::fs::rename(&tmp.0, &target).map_err(io_at(OutputStep::Rename, &tmp.0))?;
            tmp.keep();
            Ok(())
        }
    }
}

/// A temporary file beside an output, removed on drop unless kept.
struct Temp(PathBuf);

impl Temp {
    fn beside(target: &Path) -> Temp {
        let dir = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let mut name = std::ffi::OsString::from(".");
        name.push(target.file_name().unwrap_or("output".as_ref()));
        name.push(format!(".tmp-{}", std::process::id()));
        Temp(dir.join(name))
    }

    fn keep(mut self) {
        self.0 = PathBuf::new();
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if !self.0.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::{FileTypeExt, symlink};

    fn put(path: &Path, bytes: &[u8]) -> Result<(), OutputError<io::Error>> {
        write_output(path, |w| w.write_all(bytes))
    }

    #[test]
    fn a_new_file_and_a_replaced_one_leave_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        put(&p, b"one").unwrap();
        put(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_symlink_stays_a_link_and_its_target_gets_the_bytes() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("real")).unwrap();
        let target = dir.path().join("real/t.bin");
        std::fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.bin");
        symlink("real/t.bin", &link).unwrap();
        // A link to that link: followed to the end.
        let link2 = dir.path().join("link2.bin");
        symlink(&link, &link2).unwrap();
        put(&link2, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert!(
            std::fs::symlink_metadata(&link2)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // A dangling link makes its target.
        let dangling = dir.path().join("d.bin");
        symlink("real/made.bin", &dangling).unwrap();
        put(&dangling, b"made").unwrap();
        assert_eq!(
            std::fs::read(dir.path().join("real/made.bin")).unwrap(),
            b"made"
        );
        assert!(
            std::fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }

    #[test]
    fn a_fifo_and_a_device_are_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let status = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(status.success());
        // The reader reports over a channel: if the FIFO were replaced, its
        // open would wait forever, and the test fails on the timeout instead.
        let (tx, rx) = std::sync::mpsc::channel();
        {
            let fifo = fifo.clone();
            std::thread::spawn(move || tx.send(std::fs::read(fifo).unwrap()));
        }
        put(&fifo, b"through the pipe").unwrap();
        assert_eq!(
            rx.recv_timeout(std::time::Duration::from_secs(20))
                .expect("the FIFO got the bytes"),
            b"through the pipe"
        );
        assert!(
            std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo()
        );
        assert_eq!(
            destination(Path::new("/dev/null")).unwrap(),
            Destination::Through("/dev/null".into())
        );
        put(Path::new("/dev/null"), b"gone").unwrap();
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    }

    #[test]
    fn a_directory_and_a_link_loop_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            put(dir.path(), b"x").unwrap_err().step,
            OutputStep::Resolve
        ));
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        symlink(&b, &a).unwrap();
        symlink(&a, &b).unwrap();
        assert!(matches!(
            put(&a, b"x").unwrap_err().step,
            OutputStep::Resolve
        ));
    }
}

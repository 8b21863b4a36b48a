//! Output files. A regular file (or the file a symbolic link points to) is written atomically:
//! a temporary file beside it, flushed to disk, then renamed over it, so a run killed
//! mid-write leaves the old file or none, never half. Character devices and FIFOs
//! (`/dev/null`, a named pipe) are streamed to directly: renaming over them would replace the
//! device or the pipe with a regular file. Other kinds (folders, sockets, block devices) are
//! refused.
//!
//! The temporary files alive at any moment are kept in a process-wide registry, so that
//! [`remove_live_temps`] can remove them when an interrupt ends the run (the binary calls it
//! from its signal thread).

use std::fs::{self, File, Metadata, OpenOptions};
use std::io::{self, BufWriter, Write};
#[cfg(unix)]
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The temporary name used while `path` is being written.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.gridmap-tmp-{}", std::process::id()))
}

/// What a path names, as far as writing to it goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetKind {
    /// Nothing there yet: created through a temporary file.
    Missing,
    /// A regular file: replaced through a temporary file.
    Regular,
    /// A named pipe: streamed to.
    Fifo,
    /// A character device (`/dev/null`, a terminal): streamed to.
    CharDevice,
    /// Refused.
    Directory,
    /// Refused.
    Socket,
    /// Refused: writing a disk image this way is not what the tool is for.
    BlockDevice,
}

impl TargetKind {
    fn of(meta: &Metadata) -> TargetKind {
        let t = meta.file_type();
        if t.is_file() {
            TargetKind::Regular
        } else if t.is_dir() {
            TargetKind::Directory
        } else {
            Self::special(&t)
        }
    }

    #[cfg(unix)]
    fn special(t: &fs::FileType) -> TargetKind {
        if t.is_fifo() {
            TargetKind::Fifo
        } else if t.is_char_device() {
            TargetKind::CharDevice
        } else if t.is_block_device() {
            TargetKind::BlockDevice
        } else {
            // The remaining kind after a symlink has been followed.
            TargetKind::Socket
        }
    }

    /// Elsewhere (Windows) the standard library names no special files: a path that is
    /// neither a file nor a folder is refused like a socket.
    #[cfg(not(unix))]
    fn special(_: &fs::FileType) -> TargetKind {
        TargetKind::Socket
    }

    /// Written to directly, with no temporary file and no rename.
    pub fn is_stream(self) -> bool {
        matches!(self, TargetKind::Fifo | TargetKind::CharDevice)
    }

    /// Written through a temporary file renamed over the target.
    pub fn is_replaced(self) -> bool {
        matches!(self, TargetKind::Missing | TargetKind::Regular)
    }

    /// What it is, in messages (`regular file`, `FIFO`).
    pub fn name(self) -> &'static str {
        match self {
            TargetKind::Missing => "new file",
            TargetKind::Regular => "regular file",
            TargetKind::Fifo => "FIFO",
            TargetKind::CharDevice => "character device",
            TargetKind::Directory => "folder",
            TargetKind::Socket => "socket",
            TargetKind::BlockDevice => "block device",
        }
    }
}

/// An output path with its symbolic links followed.
#[derive(Clone, Debug)]
pub struct Target {
    /// The file that is written: `path` itself, or where its chain of links ends.
    pub resolved: PathBuf,
    /// What `resolved` is.
    pub kind: TargetKind,
    /// Metadata of `resolved`, when it exists.
    pub metadata: Option<Metadata>,
}

/// The most symbolic links followed in a row (Linux's own limit).
const MAX_LINKS: usize = 40;

/// Follows `path`'s symbolic links (the last component's; links in the folders above are
/// left to the kernel, as rename works through them) and says what the end of the chain is.
/// A dangling link resolves to the file it would create.
pub fn inspect(path: &Path) -> io::Result<Target> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        let meta = match fs::symlink_metadata(&p) {
            Ok(m) => m,
            // `folder/name` where `folder` is a file: nothing there either (the folder
            // check says why).
            Err(e) if matches!(e.kind(), io::ErrorKind::NotFound | io::ErrorKind::NotADirectory) => {
                return Ok(Target {
                    resolved: p,
                    kind: TargetKind::Missing,
                    metadata: None,
                });
            }
            Err(e) => return Err(e),
        };
        if !meta.file_type().is_symlink() {
            return Ok(Target {
                resolved: p,
                kind: TargetKind::of(&meta),
                metadata: Some(meta),
            });
        }
        let link = fs::read_link(&p)?;
        p = if link.is_absolute() {
            link
        } else {
            folder_of(&p).join(link)
        };
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links in a row"
    )))
}

/// The folder a file path lies in (`.` for a bare name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

// ---------------------------------------------------------------------------------------
// The registry of live temporary files.

/// Temporary files that exist now (or are about to): what an interrupt removes.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry, even if a thread panicked while holding it (a list of paths stays valid).
fn live_temps() -> MutexGuard<'static, Vec<PathBuf>> {
    LIVE_TEMPS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The temporary files registered now (for tests and diagnostics).
pub fn live_temp_files() -> Vec<PathBuf> {
    live_temps().clone()
}

/// A temporary file in the registry: registered before it is created (so an interrupt
/// between the two still finds it), removed from disk and registry on drop unless renamed.
struct TempFile {
    path: PathBuf,
    renamed: bool,
}

impl TempFile {
    fn register(path: PathBuf) -> TempFile {
        live_temps().push(path.clone());
        TempFile { path, renamed: false }
    }

    /// Renames the temporary over `target`, holding the registry so that an interrupt sees
    /// either the temporary (and removes it, keeping the old target) or the finished target.
    fn rename_to(mut self, target: &Path) -> io::Result<()> {
        let mut live = live_temps();
        fs::rename(&self.path, target)?;
        self.renamed = true;
        live.retain(|p| p != &self.path);
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.renamed {
            let mut live = live_temps();
            let _ = fs::remove_file(&self.path);
            live.retain(|p| p != &self.path);
        }
    }
}

/// Removes every registered temporary file; what the interrupt handler does before exiting.
/// Removes every temporary file alive now and keeps new ones from being renamed into place:
/// the cleanup a front end runs when an interrupt ends the process (the binary does it from
/// its signal thread, `cli::interrupt`). The library installs no signal handler itself.
pub fn remove_live_temps() {
    let live = live_temps();
    for p in live.iter() {
        let _ = fs::remove_file(p);
    }
    // The guard is kept until the process exits: no new temporary is renamed meanwhile.
    std::mem::forget(live);
}

// ---------------------------------------------------------------------------------------
// Writing.

fn refused(path: &Path, kind: TargetKind) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "'{}' is a {}: only regular files, FIFOs and character devices can be written",
            path.display(),
            kind.name()
        ),
    )
}

/// Writes `path` through `fill`. A new or regular file (also at the end of a symbolic link,
/// which is kept) is replaced atomically: on any error it is untouched and the temporary
/// removed. A FIFO or character device is opened and written directly (opening a FIFO waits
/// for its reader). Folders, sockets and block devices are refused.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    let target = inspect(path)?;
    match target.kind {
        TargetKind::Missing | TargetKind::Regular => replace(&target, fill),
        TargetKind::Fifo | TargetKind::CharDevice => stream(&target.resolved, fill),
        kind => Err(refused(&target.resolved, kind)),
    }
}

fn replace(target: &Target, fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    let temp = TempFile::register(temp_path(&target.resolved));
    let file = File::create(&temp.path)?;
    // A replaced file keeps its permissions (the temporary gets the umask's).
    if let Some(meta) = &target.metadata {
        file.set_permissions(meta.permissions())?;
    }
    let mut w = BufWriter::new(file);
    fill(&mut w)?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    drop(file);
    temp.rename_to(&target.resolved)
}

/// Writes to this process's standard output, streamed as to a FIFO (no temporary file: what a
/// front end offers for `-`). The descriptor is duplicated, so `fill` gets a `File` as for
/// any other output; the bytes go out in order after anything already flushed.
pub fn write_stdout(fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    io::stdout().flush()?;
    let mut w = BufWriter::new(stdout_file()?);
    fill(&mut w)?;
    w.flush()
}

#[cfg(unix)]
fn stdout_file() -> io::Result<File> {
    use std::os::fd::AsFd;
    Ok(File::from(io::stdout().as_fd().try_clone_to_owned()?))
}

#[cfg(windows)]
fn stdout_file() -> io::Result<File> {
    use std::os::windows::io::AsHandle;
    Ok(File::from(io::stdout().as_handle().try_clone_to_owned()?))
}

#[cfg(not(any(unix, windows)))]
fn stdout_file() -> io::Result<File> {
    Err(io::Error::other(
        "standard output as a file is not supported on this platform",
    ))
}

fn stream(path: &Path, fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    // No truncate, no create: the file exists and is not a regular file.
    let mut w = BufWriter::new(OpenOptions::new().write(true).open(path)?);
    fill(&mut w)?;
    w.flush()
}

// ---------------------------------------------------------------------------------------
// Checks before any work.

/// Why an output path cannot be written; the caller adds the flag and the path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unwritable {
    /// An empty path.
    #[error("the output path is empty")]
    Empty,
    /// A folder.
    #[error("is a folder, not a file")]
    Directory,
    /// A socket or block device (its kind named).
    #[error("is a {0}: only regular files, FIFOs and character devices can be written")]
    Special(&'static str),
    /// The parent folder (named) does not exist.
    #[error("folder '{0}' does not exist")]
    NoFolder(String),
    /// The parent (named) is not a folder.
    #[error("'{0}' is not a folder")]
    NotAFolder(String),
    /// The parent folder does not let a file be created in it.
    #[error("folder '{folder}' is not writable ({why})")]
    FolderNotWritable {
        /// The folder.
        folder: String,
        /// The system's reason.
        why: String,
    },
    /// The file does not open for writing (the system's reason).
    #[error("cannot be opened for writing ({0})")]
    NotWritable(String),
    /// The path's metadata cannot be read (the system's reason).
    #[error("cannot be inspected ({0})")]
    Inspect(String),
}

/// `access(2)`: whether the process may write `path` (and, for a folder, enter it), without
/// opening it (a FIFO's open would block until a reader comes); the system's reason if not.
#[cfg(unix)]
fn may_write(path: &Path, folder: bool) -> Result<(), String> {
    use nix::unistd::{AccessFlags, access};
    let flags = if folder {
        AccessFlags::W_OK | AccessFlags::X_OK
    } else {
        AccessFlags::W_OK
    };
    access(path, flags).map_err(|e| e.desc().to_string())
}

/// Elsewhere there is no `access(2)`: the probe file that `check_target` creates in the folder
/// is the check (and no path is a FIFO or a character device there).
#[cfg(not(unix))]
fn may_write(_: &Path, _: bool) -> Result<(), String> {
    Ok(())
}

/// Checks, before any work, that `path` can be written as [`write_atomic`] will write it,
/// and returns what it names. For a new or regular file: its folder exists, is a folder, and
/// a file can be created in it (tried with the temporary's own name, then removed, which also
/// catches read-only file systems and `/proc`, where even root cannot create files). For a
/// FIFO or character device: it may be opened for writing (checked without opening it).
pub fn check_target(path: &Path) -> Result<Target, Unwritable> {
    if path.as_os_str().is_empty() {
        return Err(Unwritable::Empty);
    }
    let target = inspect(path).map_err(|e| Unwritable::Inspect(e.to_string()))?;
    match target.kind {
        TargetKind::Directory => return Err(Unwritable::Directory),
        TargetKind::Socket | TargetKind::BlockDevice => return Err(Unwritable::Special(target.kind.name())),
        TargetKind::Fifo | TargetKind::CharDevice => {
            may_write(&target.resolved, false).map_err(Unwritable::NotWritable)?;
            return Ok(target);
        }
        TargetKind::Missing | TargetKind::Regular => {}
    }
    // A path ending in `/` or `..` names a folder even when it does not exist yet.
    if target.resolved.file_name().is_none() || path.to_string_lossy().ends_with('/') {
        return Err(Unwritable::Directory);
    }
    let folder = folder_of(&target.resolved);
    let shown = folder.display().to_string();
    match fs::metadata(folder) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(Unwritable::NotAFolder(shown)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Err(Unwritable::NoFolder(shown)),
        Err(e) => return Err(Unwritable::Inspect(e.to_string())),
    }
    may_write(folder, true).map_err(|why| Unwritable::FolderNotWritable {
        folder: shown.clone(),
        why,
    })?;
    let probe = TempFile::register(temp_path(&target.resolved));
    OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(&probe.path)
        .map_err(|e| Unwritable::FolderNotWritable {
            folder: shown,
            why: e.to_string(),
        })?;
    drop(probe); // removes it
    Ok(target)
}

/// [`check_target`] with its reason as text, for callers that add the flag themselves.
pub fn check_writable(path: &Path) -> Result<(), String> {
    check_target(path).map(|_| ()).map_err(|e| e.to_string())
}

#[cfg(test)]
#[cfg(unix)]
mod tests {
    use super::*;
    use nix::sys::stat::Mode;
    use nix::unistd::mkfifo;
    use std::io::{Read, Write};
    use std::os::unix::fs::symlink;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("map.png");
        fs::write(&target, b"old").unwrap();
        let err = write_atomic(&target, |w| {
            w.write_all(b"half a new fi")?;
            Err(io::Error::other("killed"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["map.png"], "temporary left behind");
        write_atomic(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["map.png"]);
    }

    #[test]
    fn the_temporary_is_registered_while_written_and_only_then() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("cells.csv");
        let tmp = temp_path(&target);
        write_atomic(&target, |w| {
            assert!(live_temp_files().contains(&tmp), "not registered while writing");
            assert!(tmp.exists());
            w.write_all(b"x")
        })
        .unwrap();
        assert!(!live_temp_files().contains(&tmp), "still registered after the rename");
        let _ = write_atomic(&target, |_| Err(io::Error::other("fails")));
        assert!(!live_temp_files().contains(&tmp), "still registered after a failure");
        assert!(!tmp.exists());
    }

    #[test]
    fn replacing_keeps_the_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("map.png");
        fs::write(&target, b"old").unwrap();
        fs::set_permissions(&target, fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::metadata(&target).unwrap().permissions().mode() & 0o777, 0o600);
    }

    #[test]
    fn classification_of_each_kind() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let file = d.join("file.csv");
        fs::write(&file, b"data").unwrap();
        let fifo = d.join("fifo.csv");
        mkfifo(&fifo, Mode::S_IRUSR | Mode::S_IWUSR).unwrap();
        let sub = d.join("sub");
        fs::create_dir(&sub).unwrap();
        let to_file = d.join("link.csv");
        symlink("file.csv", &to_file).unwrap();
        let to_fifo = d.join("link-fifo.csv");
        symlink(&fifo, &to_fifo).unwrap();
        let to_link = d.join("link-link.csv");
        symlink("link.csv", &to_link).unwrap();
        let dangling = d.join("dangling.csv");
        symlink("sub/new.csv", &dangling).unwrap();
        let looped = d.join("loop.csv");
        symlink("loop.csv", &looped).unwrap();

        let kind = |p: &Path| inspect(p).unwrap().kind;
        assert_eq!(kind(&file), TargetKind::Regular);
        assert_eq!(kind(&fifo), TargetKind::Fifo);
        assert_eq!(kind(&sub), TargetKind::Directory);
        assert_eq!(kind(&d.join("none.csv")), TargetKind::Missing);
        assert_eq!(kind(&to_file), TargetKind::Regular);
        assert_eq!(inspect(&to_file).unwrap().resolved, d.join("file.csv"));
        assert_eq!(inspect(&to_link).unwrap().resolved, d.join("file.csv"));
        assert_eq!(kind(&to_fifo), TargetKind::Fifo);
        assert_eq!(kind(&dangling), TargetKind::Missing);
        assert_eq!(inspect(&dangling).unwrap().resolved, d.join("sub/new.csv"));
        assert!(inspect(&looped).unwrap_err().to_string().contains("symbolic links"));
        assert!(TargetKind::Fifo.is_stream() && TargetKind::CharDevice.is_stream());
        assert!(!TargetKind::Regular.is_stream() && !TargetKind::Missing.is_stream());
        assert!(!TargetKind::Directory.is_replaced() && !TargetKind::Socket.is_replaced());

        // The checks agree with the kinds.
        assert!(check_target(&file).is_ok());
        assert!(check_target(&fifo).is_ok());
        assert!(check_target(&to_fifo).is_ok());
        assert!(check_target(&dangling).is_ok());
        assert_eq!(check_target(&sub).unwrap_err(), Unwritable::Directory);
        assert_eq!(check_target(&d.join("new-folder/")).unwrap_err(), Unwritable::Directory);
        // The probe is removed again.
        assert_eq!(names(d).len(), 8, "{:?}", names(d));
    }

    #[test]
    fn a_symlink_is_kept_and_its_target_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        fs::create_dir(d.join("real")).unwrap();
        fs::write(d.join("real/map.png"), b"old").unwrap();
        let link = d.join("map.png");
        symlink("real/map.png", &link).unwrap();
        write_atomic(&link, |w| w.write_all(b"new")).unwrap();
        assert!(
            fs::symlink_metadata(&link).unwrap().file_type().is_symlink(),
            "link replaced"
        );
        assert_eq!(fs::read_link(&link).unwrap(), Path::new("real/map.png"));
        assert_eq!(fs::read(d.join("real/map.png")).unwrap(), b"new");
        // The temporary lived beside the target, and nothing is left in either folder.
        assert_eq!(names(d), ["map.png", "real"]);
        assert_eq!(names(&d.join("real")), ["map.png"]);
        // A dangling link gets its target created, and stays a link.
        let dangling = d.join("new.csv");
        symlink("real/new.csv", &dangling).unwrap();
        write_atomic(&dangling, |w| w.write_all(b"made")).unwrap();
        assert!(fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(d.join("real/new.csv")).unwrap(), b"made");
    }

    #[test]
    fn a_fifo_is_streamed_to_and_stays_a_fifo() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("cells.csv");
        mkfifo(&fifo, Mode::S_IRUSR | Mode::S_IWUSR).unwrap();
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                let mut got = Vec::new();
                File::open(&fifo).unwrap().read_to_end(&mut got).unwrap();
                got
            })
        };
        // More than a pipe's buffer, so the writer really waits on the reader.
        let body: Vec<u8> = (0..200_000u32).flat_map(|i| i.to_le_bytes()).collect();
        write_atomic(&fifo, |w| w.write_all(&body)).unwrap();
        assert_eq!(reader.join().unwrap(), body);
        assert!(
            fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(),
            "FIFO replaced"
        );
        assert_eq!(names(dir.path()), ["cells.csv"], "a temporary was made");
    }

    #[test]
    fn folders_are_refused_and_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("out");
        fs::create_dir(&sub).unwrap();
        fs::write(sub.join("keep"), b"k").unwrap();
        let e = write_atomic(&sub, |w| w.write_all(b"x")).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        assert_eq!(names(&sub), ["keep"]);
        assert_eq!(names(dir.path()), ["out"]);
    }

    #[test]
    fn missing_or_unusable_folders_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        assert!(
            check_writable(&d.join("no/such/folder/map.png"))
                .unwrap_err()
                .contains("does not exist")
        );
        fs::write(d.join("plain"), b"").unwrap();
        assert!(
            check_writable(&d.join("plain/map.png"))
                .unwrap_err()
                .contains("is not a folder")
        );
        assert!(check_writable(&d.join("map.png")).is_ok());
        assert!(check_writable(d).unwrap_err().contains("is a folder"));
        assert_eq!(check_writable(Path::new("")).unwrap_err(), "the output path is empty");
    }
}

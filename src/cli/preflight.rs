//! Every output of a command checked before any work, in one call: each path can be written
//! (see [`check_target`]), no two outputs are one file, no output is one of the inputs, and
//! the estimated sizes fit the free space of their file systems.
//!
//! ```no_run
//! use crate::cli::preflight::OutputPlan;
//! # fn run(output: Option<std::path::PathBuf>, csv: Option<std::path::PathBuf>,
//! #        parts: Vec<std::path::PathBuf>) -> Result<(), String> {
//! let mut plan = OutputPlan::new();
//! plan.output_opt("-o/--output", output.as_deref(), None)
//!     .output_opt("--csv", csv.as_deref(), Some(130_000_000_000));
//! for p in &parts {
//!     plan.input("PARTS", p);
//! }
//! plan.check().map_err(|e| e.to_string())?; // "--csv a1.json: is also the input PARTS a1.json"
//! # Ok(()) }
//! ```

use gridmap::output::atomic::{Target, TargetKind, Unwritable, check_target, folder_of};
use std::fs;
use std::path::{Path, PathBuf};

/// One output of a command.
#[derive(Clone, Debug)]
struct PlannedOutput {
    flag: &'static str,
    path: PathBuf,
    estimated_bytes: Option<u64>,
    format: Format,
}

/// What an output holds, as far as `-` (standard output) goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Text that can stream (CSV, JSON, a field file): `-` is standard output.
    Stream,
    /// A PNG figure: `-` is refused (an image is no stream for a terminal or a pipe of text).
    Figure,
}

/// Whether an output path is `-`, standard output.
pub fn is_stdout(path: &std::path::Path) -> bool {
    path.as_os_str() == "-"
}

/// One input of a command (a file the command reads and must not overwrite).
#[derive(Clone, Debug)]
struct PlannedInput {
    flag: &'static str,
    path: PathBuf,
}

/// The files one command will write and read.
#[derive(Clone, Debug, Default)]
pub struct OutputPlan {
    outputs: Vec<PlannedOutput>,
    inputs: Vec<PlannedInput>,
}

/// Why a plan is refused. Display is one line, `FLAG PATH: why`, for the command line to
/// print after `error: ` (a usage error: exit 2).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PreflightError {
    #[error("{flag} -: a PNG figure cannot go to standard output (-): name a file")]
    FigureToStdout { flag: &'static str },
    #[error("{flag} -: standard output (-) is already the output of {other}: give one of them a file")]
    StdoutTwice { flag: &'static str, other: &'static str },
    #[error("{flag} {}: {why}", .path.display())]
    Unwritable {
        flag: &'static str,
        path: PathBuf,
        why: Unwritable,
    },
    #[error("{flag} {}: is also the path of {other}", .path.display())]
    SameOutput {
        flag: &'static str,
        path: PathBuf,
        other: &'static str,
    },
    #[error("{flag} {}: is also the input {input} {}; writing it would destroy that input", .path.display(), .input_path.display())]
    OutputIsInput {
        flag: &'static str,
        path: PathBuf,
        input: &'static str,
        input_path: PathBuf,
    },
    #[error(
        "{flag} {}: needs about {}{}, but its file system has only {} free",
        .path.display(),
        indicatif::DecimalBytes(*.needed),
        together(.with),
        indicatif::DecimalBytes(*.free)
    )]
    NoSpace {
        flag: &'static str,
        path: PathBuf,
        /// Bytes of this output and of `with`, the outputs before it on that file system.
        needed: u64,
        free: u64,
        with: Vec<&'static str>,
    },
}

impl PreflightError {
    #[cfg(test)]
    /// The flag the error is about (the later one of two clashing outputs).
    pub fn flag(&self) -> &'static str {
        match self {
            PreflightError::Unwritable { flag, .. }
            | PreflightError::FigureToStdout { flag }
            | PreflightError::StdoutTwice { flag, .. }
            | PreflightError::SameOutput { flag, .. }
            | PreflightError::OutputIsInput { flag, .. }
            | PreflightError::NoSpace { flag, .. } => flag,
        }
    }
}

fn together(with: &[&'static str]) -> String {
    if with.is_empty() {
        String::new()
    } else {
        format!(" together with {}", with.join(", "))
    }
}

/// A file's device and inode (unix); elsewhere `None`, and files are told apart by their
/// canonical paths alone.
#[cfg(unix)]
fn file_id(meta: &fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn file_id(_: &fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// The bytes free to an unprivileged writer on `folder`'s file system (unix); elsewhere
/// `None`, and the space check is skipped (the write itself still reports a full disk).
#[cfg(unix)]
fn free_bytes(folder: &Path) -> Option<u64> {
    let stats = nix::sys::statvfs::statvfs(folder).ok()?;
    Some((stats.blocks_available() as u64).saturating_mul(stats.fragment_size() as u64))
}

#[cfg(not(unix))]
fn free_bytes(_: &Path) -> Option<u64> {
    None
}

/// What identifies a file: its canonical path (for a file still to be created, its folder's
/// canonical path and its name), and its device and inode when it exists.
#[derive(Clone, Debug)]
struct Identity {
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of(path: &Path) -> Identity {
        let inode = fs::metadata(path).ok().and_then(|m| file_id(&m));
        let canonical = fs::canonicalize(path).unwrap_or_else(|_| {
            // Not there yet: the canonical folder and the name.
            let folder = fs::canonicalize(folder_of(path)).unwrap_or_else(|_| folder_of(path).to_path_buf());
            match path.file_name() {
                Some(name) => folder.join(name),
                None => path.to_path_buf(),
            }
        });
        Identity { canonical, inode }
    }

    fn same(&self, other: &Identity) -> bool {
        self.canonical == other.canonical || (self.inode.is_some() && self.inode == other.inode)
    }
}

impl OutputPlan {
    pub fn new() -> OutputPlan {
        OutputPlan::default()
    }

    /// An output `path` given with `flag`, and the bytes it will take if known (an upper
    /// estimate: it is compared with the free space).
    /// A streamable output (CSV, JSON): `-` is standard output.
    pub fn output(&mut self, flag: &'static str, path: impl Into<PathBuf>, estimated_bytes: Option<u64>) -> &mut Self {
        self.outputs.push(PlannedOutput {
            flag,
            path: path.into(),
            estimated_bytes,
            format: Format::Stream,
        });
        self
    }

    /// An output of `format`, where given.
    pub fn output_as(&mut self, flag: &'static str, path: Option<&Path>, format: Format) -> &mut Self {
        if let Some(p) = path {
            self.outputs.push(PlannedOutput {
                flag,
                path: p.to_path_buf(),
                estimated_bytes: None,
                format,
            });
        }
        self
    }

    /// A PNG figure, where given: `-` is refused.
    pub fn figure_opt(&mut self, flag: &'static str, path: Option<&Path>) -> &mut Self {
        self.output_as(flag, path, Format::Figure)
    }

    /// The flag of the output that goes to standard output (`-`), if one does.
    pub fn stdout_output(&self) -> Option<&'static str> {
        self.outputs.iter().find(|o| is_stdout(&o.path)).map(|o| o.flag)
    }

    /// [`OutputPlan::output`] for an optional flag: nothing when `path` is `None`.
    pub fn output_opt(&mut self, flag: &'static str, path: Option<&Path>, estimated_bytes: Option<u64>) -> &mut Self {
        if let Some(p) = path {
            self.output(flag, p, estimated_bytes);
        }
        self
    }

    /// An input `path` given with `flag` (or a positional name like `PARTS`).
    pub fn input(&mut self, flag: &'static str, path: impl Into<PathBuf>) -> &mut Self {
        self.inputs.push(PlannedInput {
            flag,
            path: path.into(),
        });
        self
    }

    /// Checks the whole plan; the first problem found is the error. Outputs are checked in
    /// the order they were added. Nothing is written (a file-creation probe in each output's
    /// folder is removed at once, see [`check_target`]).
    pub fn check(&self) -> Result<(), PreflightError> {
        let mut checked: Vec<(&PlannedOutput, Target, Identity)> = Vec::new();
        let mut stdout: Option<&'static str> = None;
        for out in &self.outputs {
            if is_stdout(&out.path) {
                if out.format == Format::Figure {
                    return Err(PreflightError::FigureToStdout { flag: out.flag });
                }
                if let Some(other) = stdout {
                    return Err(PreflightError::StdoutTwice { flag: out.flag, other });
                }
                stdout = Some(out.flag);
                continue;
            }
            let target = check_target(&out.path).map_err(|why| PreflightError::Unwritable {
                flag: out.flag,
                path: out.path.clone(),
                why,
            })?;
            let id = Identity::of(&target.resolved);
            // Writing a character device twice (`/dev/null` for every output) harms nothing.
            if target.kind != TargetKind::CharDevice
                && let Some((earlier, _, _)) = checked.iter().find(|(_, _, other)| other.same(&id))
            {
                return Err(PreflightError::SameOutput {
                    flag: out.flag,
                    path: out.path.clone(),
                    other: earlier.flag,
                });
            }
            if target.kind != TargetKind::CharDevice {
                for input in &self.inputs {
                    if Identity::of(&input.path).same(&id) {
                        return Err(PreflightError::OutputIsInput {
                            flag: out.flag,
                            path: out.path.clone(),
                            input: input.flag,
                            input_path: input.path.clone(),
                        });
                    }
                }
            }
            checked.push((out, target, id));
        }
        self.check_space(&checked)
    }

    /// Estimated sizes, summed per file system, against its free space. A replaced file's
    /// old bytes are freed only after the rename, so they do not count as free. Streams
    /// (FIFOs, character devices) take no space.
    fn check_space(&self, checked: &[(&PlannedOutput, Target, Identity)]) -> Result<(), PreflightError> {
        // (device, bytes so far, flags so far)
        let mut per_fs: Vec<(u64, u64, Vec<&'static str>)> = Vec::new();
        for (out, target, _) in checked {
            let Some(bytes) = out.estimated_bytes else { continue };
            if !target.kind.is_replaced() {
                continue;
            }
            let folder = folder_of(&target.resolved);
            // The folder was checked to exist; if it vanished since, the write reports it.
            let Some((dev, _)) = fs::metadata(folder).ok().and_then(|m| file_id(&m)) else {
                continue;
            };
            let Some(free) = free_bytes(folder) else { continue };
            let slot = match per_fs.iter().position(|(d, _, _)| *d == dev) {
                Some(i) => i,
                None => {
                    per_fs.push((dev, 0, Vec::new()));
                    per_fs.len() - 1
                }
            };
            let (_, sum, flags) = &mut per_fs[slot];
            let needed = sum.saturating_add(bytes);
            if needed > free {
                return Err(PreflightError::NoSpace {
                    flag: out.flag,
                    path: out.path.clone(),
                    needed,
                    free,
                    with: flags.clone(),
                });
            }
            *sum = needed;
            flags.push(out.flag);
        }
        Ok(())
    }
}

#[cfg(test)]
#[cfg(unix)]
mod tests {
    use super::*;
    use nix::sys::stat::Mode;
    use nix::unistd::mkfifo;
    use std::os::unix::fs::symlink;

    fn free_bytes(dir: &Path) -> u64 {
        let s = nix::sys::statvfs::statvfs(dir).unwrap();
        s.blocks_available() as u64 * s.fragment_size() as u64
    }

    #[test]
    fn a_valid_plan_passes() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        fs::write(d.join("a1.json"), b"{}").unwrap();
        fs::write(d.join("a2.json"), b"{}").unwrap();
        fs::write(d.join("old.png"), b"old").unwrap();
        mkfifo(&d.join("fifo.csv"), Mode::S_IRUSR | Mode::S_IWUSR).unwrap();
        let mut plan = OutputPlan::new();
        plan.output("-o/--output", d.join("merged.json"), Some(1000))
            .output("--plot", d.join("old.png"), Some(1000))
            .output_opt("--csv", Some(&d.join("fifo.csv")), Some(u64::MAX))
            .output_opt("--json", None, Some(u64::MAX))
            .input("PARTS", d.join("a1.json"))
            .input("PARTS", d.join("a2.json"));
        assert_eq!(plan.check(), Ok(()));
        // Nothing was written or left behind.
        let mut names: Vec<_> = fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        names.sort();
        assert_eq!(names, ["a1.json", "a2.json", "fifo.csv", "old.png"]);
        assert_eq!(fs::read(d.join("old.png")).unwrap(), b"old");
    }

    #[test]
    fn two_outputs_on_one_file_name_both_flags() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let same = d.join("same.png");
        let e = OutputPlan::new()
            .output("-o/--output", &same, None)
            .output("--csv", &same, None)
            .check()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("--csv {}: is also the path of -o/--output", same.display())
        );
        assert_eq!(e.flag(), "--csv");
        // Spelled differently, the same new file.
        let dotted = d.join(".").join("same.png");
        let e = OutputPlan::new()
            .output("-o/--output", &same, None)
            .output("--csv", &dotted, None)
            .check()
            .unwrap_err();
        assert!(
            matches!(
                e,
                PreflightError::SameOutput {
                    other: "-o/--output",
                    ..
                }
            ),
            "{e}"
        );
        // Through a symbolic link, and through a hard link (same device and inode).
        fs::write(&same, b"png").unwrap();
        symlink("same.png", d.join("link.png")).unwrap();
        fs::hard_link(&same, d.join("hard.png")).unwrap();
        for other in ["link.png", "hard.png"] {
            let e = OutputPlan::new()
                .output("-o/--output", &same, None)
                .output("--plot", d.join(other), None)
                .check()
                .unwrap_err();
            assert!(
                matches!(e, PreflightError::SameOutput { flag: "--plot", .. }),
                "{other}: {e}"
            );
        }
        // Negative control: two different files pass.
        assert_eq!(
            OutputPlan::new()
                .output("-o/--output", &same, None)
                .output("--csv", d.join("other.csv"), None)
                .check(),
            Ok(())
        );
        assert_eq!(fs::read(&same).unwrap(), b"png");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for name in ["a1.json", "a2.json", "a3.json"] {
            fs::write(d.join(name), name).unwrap();
        }
        let plan = |out: &str, csv: Option<PathBuf>| {
            let mut p = OutputPlan::new();
            p.output("-o/--output", d.join(out), None)
                .output_opt("--csv", csv.as_deref(), None);
            for name in ["a1.json", "a2.json", "a3.json"] {
                p.input("PARTS", d.join(name));
            }
            p.check()
        };
        let e = plan("a1.json", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "-o/--output {}: is also the input PARTS {}; writing it would destroy that input",
                d.join("a1.json").display(),
                d.join("a1.json").display()
            )
        );
        let e = plan("merged.json", Some(d.join("./a2.json"))).unwrap_err();
        assert!(matches!(e, PreflightError::OutputIsInput { flag: "--csv", .. }), "{e}");
        // By inode: a hard link to an input.
        fs::hard_link(d.join("a3.json"), d.join("again.json")).unwrap();
        let e = plan("again.json", None).unwrap_err();
        assert!(
            matches!(
                e,
                PreflightError::OutputIsInput {
                    flag: "-o/--output",
                    ..
                }
            ),
            "{e}"
        );
        // Negative control.
        assert_eq!(plan("merged.json", Some(d.join("merged.csv"))), Ok(()));
        for name in ["a1.json", "a2.json", "a3.json"] {
            assert_eq!(fs::read_to_string(d.join(name)).unwrap(), name);
        }
    }

    #[test]
    fn unwritable_paths_name_the_flag() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let missing = d.join("no/such/map.png");
        let e = OutputPlan::new()
            .output("-o/--output", d.join("good.png"), None)
            .output("--csv", &missing, None)
            .check()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "--csv {}: folder '{}' does not exist",
                missing.display(),
                d.join("no/such").display()
            )
        );
        let e = OutputPlan::new().output("--csv", d, None).check().unwrap_err();
        assert_eq!(e.to_string(), format!("--csv {}: is a folder, not a file", d.display()));
        assert!(!d.join("good.png").exists(), "a check wrote a file");
    }

    #[test]
    fn outputs_larger_than_the_free_space_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let free = free_bytes(d);
        let e = OutputPlan::new()
            .output("--csv", d.join("cells.csv"), Some(free.saturating_mul(2).max(1 << 50)))
            .check()
            .unwrap_err();
        let text = e.to_string();
        assert!(
            text.starts_with(&format!("--csv {}: needs about ", d.join("cells.csv").display())),
            "{text}"
        );
        assert!(
            text.contains("but its file system has only") && text.ends_with(" free"),
            "{text}"
        );
        // Two outputs that fit alone but not together.
        let e = OutputPlan::new()
            .output("-o/--output", d.join("a.json"), Some(free / 2 + free / 4))
            .output("--csv", d.join("b.csv"), Some(free / 2 + free / 4))
            .check()
            .unwrap_err();
        assert!(e.to_string().contains("together with -o/--output"), "{e}");
        assert_eq!(e.flag(), "--csv");
        // A FIFO takes no space: any estimate passes.
        mkfifo(&d.join("fifo.csv"), Mode::S_IRUSR | Mode::S_IWUSR).unwrap();
        assert_eq!(
            OutputPlan::new()
                .output("--csv", d.join("fifo.csv"), Some(u64::MAX))
                .check(),
            Ok(())
        );
        // Negative control: a small estimate passes.
        assert_eq!(
            OutputPlan::new()
                .output("--csv", d.join("cells.csv"), Some(1000))
                .check(),
            Ok(())
        );
    }
}

//! Uploaded field files: each in its own folder under one temporary folder of the server
//! (mode 0700 on unix), at most `MAX_UPLOADS` kept (the oldest goes first), all removed when
//! the server stops (also on an interrupt: `cli::interrupt`).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Uploads kept at once.
pub(crate) const MAX_UPLOADS: usize = 32;

pub(crate) struct Uploads {
    root: PathBuf,
    /// The largest upload, bytes.
    pub(crate) max_bytes: u64,
    next: AtomicU64,
    /// (id, file), oldest first.
    files: Mutex<VecDeque<(String, PathBuf)>>,
}

impl Uploads {
    /// A new, empty temporary folder.
    pub(crate) fn new(max_bytes: u64) -> std::io::Result<Uploads> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let root = std::env::temp_dir().join(format!("gridmap-serve-{}-{nanos}", std::process::id()));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        builder.create(&root)?;
        Ok(Uploads {
            root,
            max_bytes,
            next: AtomicU64::new(1),
            files: Mutex::new(VecDeque::new()),
        })
    }

    pub(crate) fn root(&self) -> &Path {
        &self.root
    }

    fn files(&self) -> std::sync::MutexGuard<'_, VecDeque<(String, PathBuf)>> {
        self.files.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Stores `bytes` as `name` (reduced to letters, digits, `.`, `-` and `_`): its id and path.
    pub(crate) fn add(&self, name: &str, bytes: &[u8]) -> std::io::Result<(String, PathBuf)> {
        let id = format!("f{}", self.next.fetch_add(1, Ordering::Relaxed));
        let folder = self.root.join(&id);
        std::fs::create_dir(&folder)?;
        let path = folder.join(safe_name(name));
        std::fs::write(&path, bytes)?;
        let mut files = self.files();
        files.push_back((id.clone(), path.clone()));
        while files.len() > MAX_UPLOADS {
            if let Some((old, _)) = files.pop_front() {
                let _ = std::fs::remove_dir_all(self.root.join(old));
            }
        }
        Ok((id, path))
    }

    /// The file of upload `id`.
    pub(crate) fn path(&self, id: &str) -> Option<PathBuf> {
        self.files().iter().find(|(i, _)| i == id).map(|(_, p)| p.clone())
    }

    /// Forgets upload `id` and removes its file.
    pub(crate) fn remove(&self, id: &str) {
        self.files().retain(|(i, _)| i != id);
        let _ = std::fs::remove_dir_all(self.root.join(id));
    }

    /// A message without the temporary folders: `/tmp/gridmap-serve-1-2/f3/chip.csv` becomes
    /// `chip.csv`, the name the page uploaded.
    pub(crate) fn scrub(&self, text: &str) -> String {
        let mut out = text.to_string();
        for (id, _) in self.files().iter() {
            out = out.replace(&format!("{}/", self.root.join(id).display()), "");
        }
        out
    }
}

impl Drop for Uploads {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

/// The file name of an upload: its last path part, reduced to safe characters, never empty
/// and never starting with a dot.
fn safe_name(name: &str) -> String {
    let last = name.rsplit(['/', '\\']).next().unwrap_or("");
    let kept: String = last
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
        .take(80)
        .collect();
    let kept = kept.trim_start_matches('.');
    if kept.is_empty() {
        "field.csv".to_string()
    } else {
        kept.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lose_folders_and_odd_characters() {
        assert_eq!(safe_name("../../etc/passwd"), "passwd");
        assert_eq!(safe_name("C:\\lab\\chip 1.csv"), "chip1.csv");
        assert_eq!(safe_name(".hidden"), "hidden");
        assert_eq!(safe_name("///"), "field.csv");
        // Control: a plain name is kept as it is.
        assert_eq!(safe_name("comsol_export-2.txt"), "comsol_export-2.txt");
    }

    #[test]
    fn uploads_are_kept_scrubbed_and_removed() {
        let u = Uploads::new(1 << 20).unwrap();
        let (id, path) = u.add("a.csv", b"x,1\n").unwrap();
        assert!(path.starts_with(u.root()) && path.is_file());
        assert_eq!(u.path(&id), Some(path.clone()));
        assert_eq!(
            u.scrub(&format!("--field {}: bad", path.display())),
            "--field a.csv: bad"
        );
        u.remove(&id);
        assert!(!path.exists() && u.path(&id).is_none());
        let root = u.root().to_path_buf();
        drop(u);
        assert!(!root.exists());
    }
}

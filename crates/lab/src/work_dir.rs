//! Where `fleet suite` and `fleet bench` put the run directories of the
//! fleets they start: a directory the user asked to keep, or a temporary
//! one that goes when the command ends.

use anyhow::Context;
use std::path::{Path, PathBuf};

/// The directory the runs go to, removed on drop unless the user keeps it.
pub struct WorkDir {
    pub path: PathBuf,
    remove: bool,
}

impl WorkDir {
    /// `keep` if given (kept), else `<temp>/<name>-<pid>` (removed on drop).
    pub fn new(keep: Option<&Path>, name: &str) -> anyhow::Result<Self> {
        let (path, remove) = match keep {
            Some(p) => (p.to_path_buf(), false),
            None => (
                std::env::temp_dir().join(format!("{name}-{}", std::process::id())),
                true,
            ),
        };
        std::fs::create_dir_all(&path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self { path, remove })
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        if self.remove {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

//! `fleet reference` (hidden): writes docs/reference from the code.

use std::path::PathBuf;

/// Write the reference files (docs/reference/*.md) from the code: the
/// command line, the scenario keys, the run directory, the exit codes.
/// Maintainers run `fleet reference docs/reference` after changing any of
/// them; a test fails while the committed files differ.
#[derive(clap::Args, Debug)]
pub struct Reference {
    /// Where to write them.
    pub dir: PathBuf,
}

impl Reference {
    /// Writes the reference of `cli`, the whole command line.
    pub fn execute(self, cli: clap::Command) -> anyhow::Result<i32> {
        for path in crate::reference::write(&self.dir, &cli)? {
            println!("{}", path.display());
        }
        Ok(runtime::exit::OK)
    }
}

//! `fleet completions`.

/// Print a shell's completion script for `fleet`.
///
/// Examples:
///   fleet completions bash > ~/.local/share/bash-completion/completions/fleet
///   fleet completions zsh > ~/.zfunc/_fleet
///   fleet completions fish > ~/.config/fish/completions/fleet.fish
///
/// Exit codes: 0 printed, 2 an unknown shell.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Completions {
    /// The shell to complete in.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

impl Completions {
    /// Prints the script for `cli`, the whole command line.
    pub fn execute(self, mut cli: clap::Command) -> anyhow::Result<i32> {
        let name = cli.get_name().to_string();
        clap_complete::generate(self.shell, &mut cli, name, &mut std::io::stdout());
        Ok(runtime::exit::OK)
    }
}

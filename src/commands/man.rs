//! `fleet man`.

use anyhow::Context;
use runtime::exit::BadInput;

/// Print the manual page of `fleet`, or of one of its subcommands, as
/// roff: read it with `man -l`.
///
/// Examples:
///   fleet man | man -l -
///   fleet man run | man -l -
///   fleet man > /usr/local/share/man/man1/fleet.1
///
/// Exit codes: 0 printed, 2 no such subcommand.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Man {
    /// A subcommand (`run`, `bench`, ...): its page, fleet-SUBCOMMAND(1).
    pub subcommand: Option<String>,
}

impl Man {
    /// Prints the page of `cli`, the whole command line, or of its
    /// subcommand.
    pub fn execute(self, cli: clap::Command) -> anyhow::Result<i32> {
        let page = page(cli, self.subcommand.as_deref())?;
        std::io::Write::write_all(&mut std::io::stdout(), &page).context("cannot print")?;
        Ok(runtime::exit::OK)
    }
}

/// The roff of the page of `cli` or of its visible `subcommand`.
pub fn page(cli: clap::Command, subcommand: Option<&str>) -> anyhow::Result<Vec<u8>> {
    let cli = cli.name("fleet");
    let command = match subcommand {
        None => cli,
        Some(name) => {
            let visible = |c: &&clap::Command| !c.is_hide_set() && c.get_name() != "help";
            let found = cli
                .get_subcommands()
                .filter(visible)
                .find(|c| c.get_name() == name)
                .cloned();
            let Some(found) = found else {
                let names: Vec<&str> = cli
                    .get_subcommands()
                    .filter(visible)
                    .map(|c| c.get_name())
                    .collect();
                return Err(BadInput(format!(
                    "no subcommand {name:?}; one of {}",
                    names.join(", ")
                ))
                .into());
            };
            // The page's title and synopsis name the whole command.
            found
                .clone()
                .name(format!("fleet-{name}"))
                .bin_name(format!("fleet {name}"))
                .version(cli.get_version().unwrap_or_default().to_string())
        }
    };
    let mut out = Vec::new();
    clap_mangen::Man::new(command)
        .render(&mut out)
        .context("cannot render the page")?;
    Ok(out)
}

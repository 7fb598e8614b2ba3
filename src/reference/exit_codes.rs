//! exit-codes.md: what each subcommand's exit code means, from the
//! "Exit codes:" paragraph of its help.

use crate::reference::cli::visible;
use crate::reference::markdown::{generated, table};

/// The "Exit codes: ..." paragraph of a long help, joined on one line.
pub fn paragraph(long_help: &str) -> Option<String> {
    let start = long_help.find("Exit codes:")?;
    let rest = &long_help[start + "Exit codes:".len()..];
    let end = rest.find("\n\n").unwrap_or(rest.len());
    let text: Vec<&str> = rest[..end].split_whitespace().collect();
    Some(text.join(" "))
}

pub fn markdown(cli: &clap::Command) -> String {
    let mut out = String::from("# Exit codes\n\n");
    out += &generated("each command's help (`fleet COMMAND --help`)");
    out += "\nEvery command exits 2 on bad input (a flag, a scenario, a fleet name; the \
            error names what is wrong), 130 on Ctrl-C (SIGINT) and 143 on SIGTERM, having \
            stopped what it started. What 0 and 1 mean depends on the command:\n\n";
    let rows: Vec<Vec<String>> = visible(cli)
        .iter()
        .map(|c| {
            let long = c
                .get_long_about()
                .map(|a| a.to_string())
                .unwrap_or_default();
            vec![
                format!("`fleet {}`", c.get_name()),
                paragraph(&long).unwrap_or_default(),
            ]
        })
        .collect();
    out += &table(&["command", "exit codes"], &rows);
    out
}

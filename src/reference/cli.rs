//! cli.md: every visible subcommand of `fleet`, with its help and every
//! argument and flag, its value, default and allowed values.

use crate::reference::markdown::{anchor, code, generated, table};

/// The subcommands `fleet --help` lists, in its order.
pub fn visible(cli: &clap::Command) -> Vec<&clap::Command> {
    cli.get_subcommands()
        .filter(|c| !c.is_hide_set() && c.get_name() != "help")
        .collect()
}

/// The arguments a subcommand's `--help` lists, but for help and version.
pub fn arguments(command: &clap::Command) -> Vec<&clap::Arg> {
    command
        .get_arguments()
        .filter(|a| !a.is_hide_set() && !["help", "version"].contains(&a.get_id().as_str()))
        .collect()
}

pub fn markdown(cli: &clap::Command) -> String {
    let mut out = String::from("# Command-line reference\n\n");
    out += &generated("the command's own definition (clap)");
    out += "\nEvery command also answers `--help` (`-h` for a summary).\n\n";
    let about = cli.get_about().map(|a| a.to_string()).unwrap_or_default();
    out += &format!("`fleet`: {about}\n\n");
    if let Some(long) = cli.get_long_about() {
        out += &format!("```text\n{}\n```\n\n", body(&long.to_string(), &about));
    }
    let rows: Vec<Vec<String>> = visible(cli)
        .iter()
        .map(|c| {
            let name = format!("fleet {}", c.get_name());
            vec![
                format!("[`{name}`](#{})", anchor(&name)),
                c.get_about().map(|a| a.to_string()).unwrap_or_default(),
            ]
        })
        .collect();
    out += &table(&["command", "what it does"], &rows);
    for command in visible(cli) {
        out += &section(command);
    }
    out
}

/// One subcommand: its help, its usage, its arguments.
fn section(command: &clap::Command) -> String {
    let name = command.get_name();
    let about = command
        .get_about()
        .map(|a| a.to_string())
        .unwrap_or_default();
    let mut out = format!("\n## fleet {name}\n\n{about}\n\n");
    if let Some(long) = command.get_long_about() {
        let rest = body(&long.to_string(), &about);
        if !rest.is_empty() {
            out += &format!("```text\n{rest}\n```\n\n");
        }
    }
    let mut usage = command.clone().bin_name(format!("fleet {name}"));
    let usage = usage.render_usage().to_string();
    let usage = usage.trim_start_matches("Usage: ");
    out += &format!("Usage: `{usage}`\n\n");
    let rows: Vec<Vec<String>> = arguments(command).iter().map(|a| row(a)).collect();
    if !rows.is_empty() {
        out += &table(&["argument", "value", "default", "description"], &rows);
    }
    out
}

/// A long help's text after its first paragraph (the about), which the
/// reference shows on its own.
fn body(long: &str, about: &str) -> String {
    long.strip_prefix(about)
        .unwrap_or(long)
        .trim_matches('\n')
        .to_string()
}

fn row(arg: &clap::Arg) -> Vec<String> {
    let values: Vec<String> = arg
        .get_value_names()
        .map(|names| names.iter().map(|n| format!("<{n}>")).collect())
        .unwrap_or_default();
    let takes_value = arg.get_action().takes_values();
    let name = match (arg.get_long(), arg.get_short()) {
        (Some(long), Some(short)) => format!("`-{short}`, `--{long}`"),
        (Some(long), None) => format!("`--{long}`"),
        (None, Some(short)) => format!("`-{short}`"),
        (None, None) => code(&format!(
            "<{}>",
            values
                .first()
                .map_or(arg.get_id().as_str().to_uppercase(), |v| v
                    .trim_matches(['<', '>'])
                    .to_string())
        )),
    };
    let value = if arg.is_positional() || !takes_value {
        String::new()
    } else if values.is_empty() {
        code(&format!("<{}>", arg.get_id().as_str().to_uppercase()))
    } else {
        code(&values.join(" "))
    };
    let defaults: Vec<String> = arg
        .get_default_values()
        .iter()
        .map(|v| v.to_string_lossy().into_owned())
        .collect();
    let default = if defaults.is_empty() || !takes_value {
        String::new()
    } else {
        code(&defaults.join(","))
    };
    let mut help = arg
        .get_long_help()
        .or(arg.get_help())
        .map(|h| h.to_string())
        .unwrap_or_default();
    let possible: Vec<String> = arg
        .get_possible_values()
        .iter()
        .filter(|p| !p.is_hide_set())
        .map(|p| format!("`{}`", p.get_name()))
        .collect();
    if !possible.is_empty() && takes_value {
        help += &format!(" One of {}.", possible.join(", "));
    }
    if arg.is_required_set() {
        help += " Required.";
    }
    vec![name, value, default, help.trim().to_string()]
}

//! The reference a user reads is the code's: docs/reference/ is what
//! `fleet reference` writes today, it lists every subcommand and every flag
//! `--help` shows and every key a scenario takes, and the completions and
//! the manual page cover every command.

use crate::common::FLEET;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fleet(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(FLEET)
        .args(args)
        .output()
        .expect("fleet starts");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn reference(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("docs/reference")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The subcommands `fleet --help` lists, but for `help`.
fn subcommands() -> Vec<String> {
    let (code, help, _) = fleet(&["--help"]);
    assert_eq!(code, 0);
    let commands = help
        .split("Commands:")
        .nth(1)
        .expect("a Commands section")
        .split("\n\n")
        .next()
        .unwrap();
    // A command's line is indented by two; its description's continuation
    // lines by more.
    commands
        .lines()
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// The long flags a `--help` text lists, in its options.
fn long_flags(help: &str) -> Vec<String> {
    help.lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with('-'))
        .flat_map(|l| l.split([' ', ',', '=', '[', '<']))
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .filter(|w| *w != "--help" && *w != "--version")
        .map(str::to_string)
        .collect()
}

/// docs/reference/ is exactly what `fleet reference` writes from the code.
#[test]
fn the_reference_is_what_the_code_says() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = fleet(&["reference", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["cli.md", "exit-codes.md", "run-dir.md", "scenario.md"]
    );
    for name in &names {
        let written = std::fs::read_to_string(dir.path().join(name)).unwrap();
        assert!(
            written == reference(name),
            "docs/reference/{name} is not what the code says; run \
             `cargo run -- reference docs/reference`"
        );
    }
}

/// Every subcommand `fleet --help` lists has a section in cli.md and a
/// row in exit-codes.md, and every long flag its `--help` shows is in its
/// section.
#[test]
fn the_cli_reference_has_every_command_and_flag() {
    let cli = reference("cli.md");
    let exits = reference("exit-codes.md");
    let commands = subcommands();
    assert!(commands.len() >= 16, "{commands:?}");
    for command in &commands {
        let heading = format!("\n## fleet {command}\n");
        let start = cli
            .find(&heading)
            .unwrap_or_else(|| panic!("cli.md has no section for `fleet {command}`"));
        let rest = &cli[start + heading.len()..];
        let section = &rest[..rest.find("\n## ").unwrap_or(rest.len())];
        let (code, help, _) = fleet(&[command, "--help"]);
        assert_eq!(code, 0, "fleet {command} --help");
        for flag in long_flags(&help) {
            assert!(
                section.contains(&format!("`{flag}`")),
                "cli.md's `fleet {command}` lacks {flag}"
            );
        }
        let row = exits
            .lines()
            .find(|l| l.starts_with(&format!("| `fleet {command}` |")))
            .unwrap_or_else(|| panic!("exit-codes.md has no row for `fleet {command}`"));
        assert!(row.contains(" 0 "), "{row}");
    }
}

/// A scenario's every key, as a file writes them: `world.dt`,
/// `robots[].start`.
fn scenario_keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (name, value) in table {
        match value {
            toml::Value::Table(t) => scenario_keys(t, &format!("{prefix}{name}."), out),
            toml::Value::Array(items) if items.iter().all(toml::Value::is_table) => {
                for item in items {
                    scenario_keys(item.as_table().unwrap(), &format!("{prefix}{name}[]."), out);
                }
            }
            _ => out.push(format!("{prefix}{name}")),
        }
    }
}

/// Every key a scenario accepts (every optional part filled in, written
/// out by the schema itself) is in scenario.md, under its table.
#[test]
fn the_scenario_reference_has_every_key() {
    use shared::scenario::{ObstacleSpec, RobotSpec, Scenario};
    let mut scenario = Scenario::load("paper-2").unwrap();
    scenario.robots = vec![RobotSpec::new([0.0, 0.0], [1.0, 1.0])];
    let mut moving = ObstacleSpec::standing([3.0, 3.0], 0.1, 0.2);
    moving.waypoints = vec![[4.0, 3.0]];
    moving.speed = 0.1;
    scenario.obstacles = vec![moving];
    let table: toml::Table = toml::from_str(&scenario.to_toml()).unwrap();
    let mut keys = Vec::new();
    scenario_keys(&table, "", &mut keys);
    keys.sort();
    keys.dedup();
    assert!(keys.len() > 40, "{keys:?}");
    let doc = reference("scenario.md");
    for key in &keys {
        let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
        let heading = match table {
            "" => "## Top level".to_string(),
            t if t.ends_with("[]") => format!("## `[[{}]]`", t.trim_end_matches("[]")),
            t => format!("## `[{t}]`"),
        };
        let start = doc
            .find(&format!("{heading}\n"))
            .unwrap_or_else(|| panic!("scenario.md has no table {heading}"));
        let rest = &doc[start + heading.len()..];
        let section = &rest[..rest.find("\n## ").unwrap_or(rest.len())];
        assert!(
            section.contains(&format!("| `{leaf}` |")),
            "scenario.md does not document `{key}`"
        );
    }
}

/// `fleet completions SHELL` prints a script that knows every command.
#[test]
fn completions_know_every_command() {
    let (code, bash, stderr) = fleet(&["completions", "bash"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(bash.contains("complete -F _fleet"), "{bash}");
    for command in subcommands() {
        assert!(bash.contains(&command), "bash completion lacks {command}");
    }
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        let (code, script, _) = fleet(&["completions", shell]);
        assert_eq!(code, 0, "{shell}");
        assert!(script.contains("run"), "{shell}");
    }
    let (code, _, stderr) = fleet(&["completions", "tcsh"]);
    assert_eq!(code, 2, "{stderr}");
}

/// `fleet man` is a manual page (roff) with every command; `fleet man
/// COMMAND` is that command's, with every flag its `--help` shows. (CI
/// renders both with `man -l`, warnings as errors.)
#[test]
fn the_manual_pages_cover_every_command_and_flag() {
    let (code, page, stderr) = fleet(&["man"]);
    assert_eq!(code, 0, "{stderr}");
    for section in [".TH fleet 1", ".SH NAME", ".SH SYNOPSIS", ".SH DESCRIPTION"] {
        assert!(page.contains(section), "fleet(1) lacks {section}");
    }
    for command in subcommands() {
        assert!(page.contains(&command), "fleet(1) lacks {command}");
        let (code, page, stderr) = fleet(&["man", &command]);
        assert_eq!(code, 0, "{stderr}");
        assert!(page.contains(&format!(".TH fleet-{command} 1")), "{page}");
        let (_, help, _) = fleet(&[&command, "--help"]);
        for flag in long_flags(&help) {
            // roff escapes the dashes: \-\-out.
            let escaped = flag.replace('-', "\\-");
            assert!(page.contains(&escaped), "fleet-{command}(1) lacks {flag}");
        }
    }
    let (code, _, stderr) = fleet(&["man", "nope"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("run, scenarios"), "{stderr}");
}

/// The README and every Markdown file under docs/.
fn markdown_files() -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("README.md")];
    let mut dirs = vec![root.join("docs")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                files.push(path);
            }
        }
    }
    files
}

/// Every relative link in the README and docs/ leads to a file that exists.
#[test]
fn every_link_in_the_docs_resolves() {
    let files = markdown_files();
    let mut broken = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for link in text.split("](").skip(1) {
            let target = link.split(')').next().unwrap_or("");
            let target = target.split('#').next().unwrap_or("");
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let path = file.parent().unwrap_or(Path::new(".")).join(target);
            if !path.exists() {
                broken.push(format!("{}: {target}", file.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

/// Every `cargo test --test NAME` the docs show names a test target that
/// exists (`tests/NAME.rs` or `tests/NAME/main.rs`): the end-to-end files
/// were once binaries of their own, and a command naming one would now
/// fail. The dated notes are a record, left as they were written.
#[test]
fn every_test_target_the_docs_name_exists() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut named = 0;
    let mut missing = Vec::new();
    for file in markdown_files() {
        if file.components().any(|c| c.as_os_str() == "notes") {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        for command in text.split("cargo test").skip(1) {
            let command = command.split(['`', '\n']).next().unwrap_or("");
            let mut words = command.split_whitespace();
            while let Some(word) = words.next() {
                if word != "--test" {
                    continue;
                }
                let Some(name) = words.next() else { continue };
                named += 1;
                let single = root.join("tests").join(format!("{name}.rs"));
                let folder = root.join("tests").join(name).join("main.rs");
                if !single.exists() && !folder.exists() {
                    missing.push(format!("{}: --test {name}", file.display()));
                }
            }
        }
    }
    assert!(
        named > 0,
        "the docs name no test target: is the search right?"
    );
    assert!(
        missing.is_empty(),
        "no such test target:\n{}",
        missing.join("\n")
    );
}

/// The guide names every key of a `fleet bench --json` row, the bench's
/// output a script reads.
#[test]
fn the_guide_names_every_bench_key() {
    let guide =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/guide.md")).unwrap();
    for key in lab::bench::BENCH_KEYS {
        assert!(
            guide.contains(&format!("`{key}`")),
            "docs/guide.md does not name `{key}`"
        );
    }
}

//! Markdown the reference files share.

/// The line every generated file starts with, under its title.
pub fn generated(what: &str) -> String {
    format!(
        "Generated from {what} by `fleet reference docs/reference`; a test fails when \
         this file and the code differ. Do not edit it by hand.\n"
    )
}

/// A table: a header row, then one row per entry. A `|` in a cell is
/// escaped and a line break becomes a space, so every row stays one line.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let cell = |c: &str| c.replace('|', "\\|").replace('\n', " ");
    let line = |cells: Vec<String>| format!("| {} |\n", cells.join(" | "));
    let mut out = line(header.iter().map(|h| cell(h)).collect());
    out += &line(header.iter().map(|_| "---".to_string()).collect());
    for row in rows {
        out += &line(row.iter().map(|c| cell(c)).collect());
    }
    out
}

/// `text` as inline code (nothing when empty).
pub fn code(text: &str) -> String {
    if text.is_empty() {
        String::new()
    } else {
        format!("`{text}`")
    }
}

/// The anchor GitHub gives a heading.
pub fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            'a'..='z' | '0'..='9' | '-' | '_' => Some(c),
            ' ' => Some('-'),
            _ => None,
        })
        .collect()
}

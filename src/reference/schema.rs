//! The keys of a JSON schema (as schemars derives one from the types and
//! their doc comments), flattened into the rows of a reference table.

use crate::reference::markdown::{code, table};
use serde_json::Value;

/// One key of the schema.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// As a file writes it: `world.dt`, `robots[].start`.
    pub path: String,
    pub kind: String,
    /// As TOML; empty when the key is required.
    pub default: String,
    pub description: String,
}

/// Every key of `schema` (a JSON schema, as schemars writes one), table by
/// table, each table's keys in alphabetical order.
pub fn keys(schema: &schemars::Schema) -> Vec<Key> {
    let schema = serde_json::to_value(schema).expect("a schema is JSON");
    let defs = schema.get("$defs").cloned().unwrap_or(Value::Null);
    let mut walk = Walk {
        defs: &defs,
        expanded: Vec::new(),
        out: Vec::new(),
    };
    walk.object(&schema, "", None);
    walk.out
}

/// A walk over a schema's objects.
struct Walk<'a> {
    defs: &'a Value,
    /// Definitions already expanded, and where: a type met again (the
    /// percentiles of every hop) is a row saying so, not its keys again.
    expanded: Vec<(String, String)>,
    out: Vec<Key>,
}

/// The definition `schema` names, if it is a reference.
fn resolve<'a>(schema: &'a Value, defs: &'a Value) -> &'a Value {
    match schema.get("$ref").and_then(Value::as_str) {
        Some(r) => defs
            .get(r.trim_start_matches("#/$defs/"))
            .expect("a reference to a definition"),
        None => schema,
    }
}

impl Walk<'_> {
    /// The keys of the object `schema` under `prefix`; `defaults` is the
    /// object's default, when it has one.
    fn object(&mut self, schema: &Value, prefix: &str, defaults: Option<&Value>) {
        let defs = self.defs;
        let schema = resolve(schema, defs);
        let Some(properties) = schema.get("properties").and_then(Value::as_object) else {
            return;
        };
        let required: Vec<&str> = schema
            .get("required")
            .and_then(Value::as_array)
            .map(|r| r.iter().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        let mut tables = Vec::new();
        for (name, property) in properties {
            let path = format!("{prefix}{name}");
            let target = resolve(property, defs);
            let optional = !required.contains(&name.as_str());
            let default = property
                .get("default")
                .or_else(|| defaults.and_then(|d| d.get(name)))
                .filter(|_| optional);
            let nested = if target.get("properties").is_some() {
                Some((path.clone() + ".", property))
            } else if let Some(items) = array_of_tables(target, defs) {
                Some((path.clone() + "[].", items))
            } else {
                map_of_tables(target, defs).map(|values| (path.clone() + ".<key>.", values))
            };
            let description = description(property)
                .or_else(|| description(target))
                .unwrap_or_default();
            let seen = nested
                .as_ref()
                .and_then(|(_, s)| definition(s))
                .and_then(|d| self.expanded.iter().find(|(name, _)| *name == d))
                .map(|(_, at)| at.clone());
            match (nested, seen) {
                (Some((prefix, schema)), None) => {
                    if let Some(d) = definition(schema) {
                        self.expanded
                            .push((d, prefix.trim_end_matches('.').to_string()));
                    }
                    let kind = if prefix.ends_with("[].") {
                        "list of tables (below)"
                    } else if prefix.ends_with("<key>.") {
                        "map of tables (below)"
                    } else {
                        "table (below)"
                    };
                    self.out.push(Key {
                        path,
                        kind: kind.into(),
                        default: match (optional, kind) {
                            (false, _) => String::new(),
                            (true, "table (below)") => "its keys'".into(),
                            (true, _) => "none".into(),
                        },
                        description,
                    });
                    tables.push((prefix, schema, default.cloned()));
                }
                (Some(_), Some(at)) => self.out.push(Key {
                    path,
                    kind: format!("as `{at}`"),
                    default: String::new(),
                    description,
                }),
                (None, _) => self.out.push(Key {
                    path,
                    kind: kind(target, defs),
                    default: match default {
                        Some(d) => toml_value(d),
                        None if optional && target.get("type") == Some(&"array".into()) => {
                            code("[]")
                        }
                        None if optional => "none".into(),
                        None => String::new(),
                    },
                    description,
                }),
            }
        }
        for (prefix, schema, default) in tables {
            self.object(schema, &prefix, default.as_ref());
        }
    }
}

/// The name of the definition `schema` refers to, if it does.
fn definition(schema: &Value) -> Option<String> {
    let r = schema.get("$ref")?.as_str()?;
    Some(r.trim_start_matches("#/$defs/").to_string())
}

/// The tables of an array of tables (`[[robots]]`), if `schema` is one.
fn array_of_tables<'a>(schema: &'a Value, defs: &'a Value) -> Option<&'a Value> {
    let items = schema.get("items")?;
    resolve(items, defs).get("properties").map(|_| items)
}

/// The tables of a map of tables (`"<id>": {...}`), if `schema` is one.
fn map_of_tables<'a>(schema: &'a Value, defs: &'a Value) -> Option<&'a Value> {
    let values = schema.get("additionalProperties")?;
    resolve(values, defs).get("properties").map(|_| values)
}

fn description(schema: &Value) -> Option<String> {
    let text = schema.get("description")?.as_str()?;
    Some(text.split_whitespace().collect::<Vec<_>>().join(" "))
}

/// The key's type as a file writes it.
fn kind(schema: &Value, defs: &Value) -> String {
    let schema = resolve(schema, defs);
    if let Some(choices) = schema.get("oneOf").or(schema.get("enum")) {
        let names: Vec<String> = choices
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| c.get("const").or(Some(c)).and_then(Value::as_str))
            .map(|n| format!("`\"{n}\"`"))
            .collect();
        return format!("one of {}", names.join(", "));
    }
    if let Some(types) = schema.get("type").and_then(Value::as_array) {
        // [T, "null"]: an optional value.
        let named: Vec<String> = types
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .map(|t| {
                kind(
                    &serde_json::json!({ "type": t, "items": schema.get("items") }),
                    defs,
                )
            })
            .collect();
        return format!("{} or null", named.join(" or "));
    }
    if let Some(any) = schema.get("anyOf").and_then(Value::as_array) {
        let named: Vec<String> = any
            .iter()
            .filter(|s| s.get("type").and_then(Value::as_str) != Some("null"))
            .map(|s| kind(s, defs))
            .collect();
        return format!("{} or null", named.join(" or "));
    }
    let ty = schema.get("type").and_then(Value::as_str).unwrap_or("");
    match ty {
        "number" => "float".into(),
        "integer" => "integer".into(),
        "boolean" => "boolean".into(),
        "string" => "string".into(),
        "array" => {
            let item = schema
                .get("items")
                .map(|i| kind(i, defs))
                .unwrap_or_default();
            match schema.get("maxItems").and_then(Value::as_u64) {
                Some(n) if schema.get("minItems").and_then(Value::as_u64) == Some(n) => {
                    format!("[{item}; {n}]")
                }
                _ => format!("[{item}, ...]"),
            }
        }
        other => other.to_string(),
    }
}

/// A default as a scenario file writes it.
fn toml_value(value: &Value) -> String {
    let text = match value {
        Value::Number(n) if n.is_f64() => {
            let f = n.as_f64().expect("a float");
            if f.fract() == 0.0 && f.abs() < 1e15 {
                format!("{f:.1}")
            } else {
                format!("{f}")
            }
        }
        Value::Array(items) => format!(
            "[{}]",
            items
                .iter()
                .map(|i| toml_value(i).trim_matches('`').to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => other.to_string(),
    };
    code(&text)
}

/// How a reference shows its keys.
pub struct Layout {
    /// The Markdown heading of each table: `##`, `###`.
    pub level: &'static str,
    /// Writes a table's heading from its path (empty: the top level).
    pub heading: fn(&str) -> String,
    /// With a default column: for files a user writes.
    pub defaults: bool,
}

/// `keys` as one table per table of the schema.
pub fn tables(keys: &[Key], layout: &Layout) -> String {
    let (level, heading) = (layout.level, layout.heading);
    let header: &[&str] = if layout.defaults {
        &["key", "type", "default", "meaning"]
    } else {
        &["key", "type", "meaning"]
    };
    let mut out = String::new();
    let mut rows: Vec<Vec<String>> = Vec::new();
    let mut current: Option<String> = None;
    let flush = |title: &Option<String>, rows: &mut Vec<Vec<String>>, out: &mut String| {
        if let (Some(title), false) = (title, rows.is_empty()) {
            *out += &format!("\n{level} {}\n\n", heading(title));
            *out += &table(header, rows);
            rows.clear();
        }
    };
    for key in keys {
        let (table_path, leaf) = match key.path.rsplit_once('.') {
            Some((t, l)) => (t.to_string(), l.to_string()),
            None => (String::new(), key.path.clone()),
        };
        if current.as_ref() != Some(&table_path) {
            flush(&current, &mut rows, &mut out);
            current = Some(table_path);
        }
        let mut row = vec![code(&leaf), key.kind.clone()];
        if layout.defaults {
            row.push(if key.default.is_empty() {
                "required".to_string()
            } else {
                key.default.clone()
            });
        }
        row.push(key.description.clone());
        rows.push(row);
    }
    flush(&current, &mut rows, &mut out);
    out
}

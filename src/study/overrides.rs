//! `--set KEY=VALUE`: a scenario key by its TOML path, applied to the parsed TOML document
//! before validation, so that the edited scenario is validated exactly as a file would be.

use toml::{Table, Value};

use super::StudyError;
use crate::scenario::{Scenario, Source};

/// One override: a TOML path (`sim.heading_sigma_deg`, `robots[1].start`) and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The path, as given.
    pub key: String,
    /// The value, parsed as TOML (a bare word that is not TOML is a string: `planner.model=paper`).
    pub value: Value,
}

impl Override {
    /// An override of `key` with `value`.
    pub fn new(key: &str, value: Value) -> Result<Self, StudyError> {
        segments(key).map_err(|message| StudyError::Override {
            text: format!("{key}={}", value_text(&value)),
            message,
        })?;
        Ok(Self {
            key: key.to_string(),
            value,
        })
    }

    /// `KEY=VALUE` as written on the command line.
    pub fn text(&self) -> String {
        format!("{}={}", self.key, value_text(&self.value))
    }
}

impl std::str::FromStr for Override {
    type Err = StudyError;
    fn from_str(s: &str) -> Result<Self, StudyError> {
        let bad = |message: &str| StudyError::Override {
            text: s.to_string(),
            message: message.to_string(),
        };
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=VALUE, e.g. sim.heading_sigma_deg=30"))?;
        let key = key.trim();
        if key.is_empty() {
            return Err(bad("the key is empty"));
        }
        Override::new(key, parse_value(value.trim()))
    }
}

/// A value as TOML (`30`, `true`, `[1.0, 2.0]`, `"x"`), or else the text as a string.
pub fn parse_value(s: &str) -> Value {
    toml::from_str::<Table>(&format!("v = {s}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(s.to_string()))
}

/// A value as written in a table or a file name: strings bare, everything else as TOML.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

enum Seg<'a> {
    Key(&'a str),
    Index(&'a str, usize),
}

fn segments(key: &str) -> Result<Vec<Seg<'_>>, String> {
    key.split('.')
        .map(|part| {
            let bad_name = |n: &str| {
                n.is_empty()
                    || !n
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            };
            match part.split_once('[') {
                None if bad_name(part) => Err(format!("'{part}' is not a key")),
                None => Ok(Seg::Key(part)),
                Some((name, rest)) => {
                    let idx = rest
                        .strip_suffix(']')
                        .and_then(|i| i.parse::<usize>().ok())
                        .ok_or_else(|| format!("'{part}': expected name[index]"))?;
                    if bad_name(name) {
                        return Err(format!("'{part}' is not a key"));
                    }
                    Ok(Seg::Index(name, idx))
                }
            }
        })
        .collect()
}

/// Sets `o` in the document (creating missing tables on the way).
pub fn apply(doc: &mut Table, o: &Override) -> Result<(), StudyError> {
    let bad = |message: String| StudyError::Override {
        text: o.text(),
        message,
    };
    let segs = segments(&o.key).map_err(bad)?;
    let mut table = doc;
    let mut path = String::new();
    for (k, seg) in segs.iter().enumerate() {
        let last = k + 1 == segs.len();
        match seg {
            Seg::Key(name) => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(name);
                if last {
                    table.insert(name.to_string(), o.value.clone());
                    return Ok(());
                }
                let next = table
                    .entry(name.to_string())
                    .or_insert_with(|| Value::Table(Table::new()));
                table = match next {
                    Value::Table(t) => t,
                    _ => return Err(bad(format!("{path} is not a table"))),
                };
            }
            Seg::Index(name, i) => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(name);
                let arr = match table.get_mut(*name) {
                    Some(Value::Array(a)) => a,
                    Some(_) => return Err(bad(format!("{path} is not an array"))),
                    None => return Err(bad(format!("the scenario has no {path}"))),
                };
                let n = arr.len();
                let item = arr.get_mut(*i).ok_or_else(|| {
                    bad(format!(
                        "{path}[{i}]: the scenario has {n} (indices from 0)"
                    ))
                })?;
                path.push_str(&format!("[{i}]"));
                if last {
                    *item = o.value.clone();
                    return Ok(());
                }
                table = match item {
                    Value::Table(t) => t,
                    _ => return Err(bad(format!("{path} is not a table"))),
                };
            }
        }
    }
    Ok(())
}

/// The scenario text with every override applied, each checked against the schema (an unknown
/// key or a wrong type is an error naming the override).
pub fn apply_all(text: &str, source: &Source, sets: &[Override]) -> Result<String, StudyError> {
    if sets.is_empty() {
        return Ok(text.to_string());
    }
    // The file itself first: its own errors keep their line and column.
    Scenario::check_schema(text, source)?;
    let mut doc: Table = toml::from_str(text).map_err(|e| StudyError::Override {
        text: sets[0].text(),
        message: format!("{source}: {e}"),
    })?;
    for o in sets {
        apply(&mut doc, o)?;
        let edited = toml::to_string(&doc).map_err(|e| StudyError::Override {
            text: o.text(),
            message: e.to_string(),
        })?;
        if let Err(e) = Scenario::check_schema(&edited, source) {
            // toml's message quotes the edited document; its last line says what is wrong.
            let msg = e.to_string();
            let what = msg
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('|'))
                .unwrap_or(&msg)
                .trim()
                .to_string();
            return Err(StudyError::Override {
                text: o.text(),
                message: format!("{}: {what}", o.key),
            });
        }
    }
    toml::to_string(&doc).map_err(|e| StudyError::Override {
        text: sets[sets.len() - 1].text(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_as_toml_or_strings() {
        assert_eq!(parse_value("30"), Value::Integer(30));
        assert_eq!(parse_value("true"), Value::Boolean(true));
        assert_eq!(parse_value("paper"), Value::String("paper".into()));
        assert_eq!(parse_value("\"paper\""), Value::String("paper".into()));
        assert!(matches!(parse_value("[1.0, 2]"), Value::Array(_)));
    }

    #[test]
    fn paths_with_indices() {
        let mut doc: Table = toml::from_str("[[robots]]\nname = \"a\"\n").unwrap();
        apply(&mut doc, &"robots[0].name=b".parse().unwrap()).unwrap();
        apply(&mut doc, &"sim.seed=3".parse().unwrap()).unwrap();
        assert_eq!(doc["robots"][0]["name"].as_str(), Some("b"));
        assert_eq!(doc["sim"]["seed"].as_integer(), Some(3));
        let e = apply(&mut doc, &"robots[4].name=c".parse().unwrap()).unwrap_err();
        assert!(e.to_string().contains("has 1"), "{e}");
        assert!("nokey".parse::<Override>().is_err());
        assert!("a..b=1".parse::<Override>().is_err());
    }
}

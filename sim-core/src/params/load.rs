//! Reading a parameter set from TOML, with `section.key=value` overrides, into one-line errors.

use super::Params;
use std::path::Path;

/// A configuration that cannot be used, with everything needed to fix it on one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {reason}")]
    Unreadable { file: String, reason: String },
    #[error("{file}: {reason}")]
    Syntax { file: String, reason: String },
    #[error("{file}: {field}: {reason}")]
    Field { file: String, field: String, reason: String },
    #[error("{file}: {field} = {value} is out of range: allowed {allowed}")]
    OutOfRange { file: String, field: String, value: String, allowed: String },
    #[error("--set {arg}: {reason}")]
    Override { arg: String, reason: String },
}

/// The top-level sections, in file order; a parameter set has exactly these.
const SECTIONS: [&str; 14] = [
    "supply",
    "motor",
    "coupling",
    "shaft",
    "gearbox",
    "chain",
    "material",
    "resistance",
    "transducers",
    "numerics",
    "protection",
    "breaker",
    "sequencer",
    "sprocket",
];

/// Sections and fields added after the first parameter files were written. A file without them
/// means what the built-in default says (the paper's model: no slack chain, no polygon effect),
/// so older files keep loading.
const OPTIONAL_SECTIONS: [&str; 1] = ["sprocket"];
const OPTIONAL_FIELDS: [(&str, &str); 2] = [("chain", "slack"), ("gearbox", "mesh_teeth")];

/// Loads `path`, applies `overrides` (`section.key=value`, TOML values) and validates the result.
pub fn load_params(path: &Path, overrides: &[String]) -> Result<Params, ConfigError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| ConfigError::Unreadable { file: file.clone(), reason: e.to_string() })?;
    let text = String::from_utf8(bytes).map_err(|e| ConfigError::Syntax {
        file: file.clone(),
        reason: format!("not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()),
    })?;
    load_with_overrides(&text, &file, overrides)
}

/// Parses and validates TOML text; `file` names it in errors.
pub fn load_params_str(text: &str, file: &str) -> Result<Params, ConfigError> {
    load_with_overrides(text, file, &[])
}

/// Parses TOML text, applies `overrides` and validates, as [`load_params`] does for a file;
/// `file` names the text in errors (a bundled config in the Python wheel).
pub fn load_params_text(text: &str, file: &str, overrides: &[String]) -> Result<Params, ConfigError> {
    load_with_overrides(text, file, overrides)
}

fn load_with_overrides(text: &str, file: &str, overrides: &[String]) -> Result<Params, ConfigError> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax {
        file: file.to_string(),
        reason: one_line_toml_error(&e, text),
    })?;
    if table.is_empty() {
        return Err(ConfigError::Syntax {
            file: file.to_string(),
            reason: "empty file: expected the sections [supply], [motor], … of a parameter set".into(),
        });
    }
    fill_optional(&mut table);
    for arg in overrides {
        apply_override(&mut table, arg)?;
    }
    let params = from_table(table, file)?;
    params.validate(file)?;
    Ok(params)
}

/// Adds the optional sections and fields a file leaves out, with the built-in default's values.
fn fill_optional(table: &mut toml::Table) {
    let defaults: toml::Table = super::DEFAULT_TOML.parse().expect("the built-in config parses");
    for section in OPTIONAL_SECTIONS {
        table.entry(section).or_insert_with(|| defaults[section].clone());
    }
    for (section, key) in OPTIONAL_FIELDS {
        if let Some(t) = table.get_mut(section).and_then(|v| v.as_table_mut()) {
            t.entry(key).or_insert_with(|| defaults[section][key].clone());
        }
    }
}

/// Deserialises section by section, so that every error names its section.
fn from_table(mut table: toml::Table, file: &str) -> Result<Params, ConfigError> {
    if let Some(unknown) = table.keys().find(|k| !SECTIONS.contains(&k.as_str())) {
        return Err(ConfigError::Field {
            file: file.to_string(),
            field: clean(unknown),
            reason: format!("unknown section; expected one of {}", SECTIONS.join(", ")),
        });
    }
    for name in SECTIONS {
        let Some(section) = table.get(name) else {
            return Err(ConfigError::Field {
                file: file.to_string(),
                field: name.to_string(),
                reason: "missing section".into(),
            });
        };
        if !section.is_table() {
            return Err(ConfigError::Field {
                file: file.to_string(),
                field: name.to_string(),
                reason: "expected a [section] table".into(),
            });
        }
        if let Some(t) = table.get_mut(name).and_then(|v| v.as_table_mut()) {
            check_types(name, t, file)?;
        }
        let section = &table[name];
        // Deserialise the section alone first: its error then carries the section's name.
        let single: toml::Table = [(name.to_string(), section.clone())].into_iter().collect();
        if let Err(e) = check_section(name, single) {
            return Err(ConfigError::Field {
                file: file.to_string(),
                field: blame(name, section).map_or_else(|| clean(name), |k| format!("{name}.{}", clean(&k))),
                reason: clean(e.message().trim()),
            });
        }
    }
    let value = toml::Value::Table(std::mem::take(&mut table));
    value
        .try_into::<Params>()
        .map_err(|e| ConfigError::Syntax { file: file.to_string(), reason: clean(e.message().trim()) })
}

/// Names and messages may hold any character (quoted TOML keys): escape the control ones, so an
/// error stays one line and never drives the terminal.
fn clean(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}

/// The field whose default value makes a failing section deserialise, if one does.
fn blame(section: &str, value: &toml::Value) -> Option<String> {
    let defaults: toml::Table = super::DEFAULT_TOML.parse().expect("the built-in config parses");
    let def = defaults.get(section)?.as_table()?;
    let user = value.as_table()?;
    user.keys()
        .find(|k| {
            let Some(d) = def.get(*k) else { return false };
            let mut fixed = user.clone();
            fixed.insert((*k).clone(), d.clone());
            let single: toml::Table =
                [(section.to_string(), toml::Value::Table(fixed))].into_iter().collect();
            check_section(section, single).is_ok()
        })
        .cloned()
}

/// The kind of a TOML value, for messages.
fn kind(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("a string ({:?})", clean(s)),
        toml::Value::Integer(i) => format!("an integer ({i})"),
        toml::Value::Float(f) => format!("a number ({f})"),
        toml::Value::Boolean(b) => format!("a boolean ({b})"),
        toml::Value::Datetime(_) => "a date".into(),
        toml::Value::Array(_) => "an array".into(),
        toml::Value::Table(_) => "a table".into(),
    }
}

/// What a field allows, from the validation itself: the default set with this one field made
/// invalid names its range.
fn allowed(section: &str, key: &str, integer: bool) -> String {
    let mut t: toml::Table = super::DEFAULT_TOML.parse().expect("the built-in config parses");
    let bad = if integer { toml::Value::Integer(i64::from(u32::MAX)) } else { toml::Value::Float(f64::NAN) };
    if let Some(s) = t.get_mut(section).and_then(|v| v.as_table_mut()) {
        s.insert(key.to_string(), bad);
    }
    let p: Result<Params, _> = toml::Value::Table(t).try_into();
    match p.ok().map(|p| p.validate("")) {
        Some(Err(ConfigError::OutOfRange { field, allowed, .. })) if field == format!("{section}.{key}") => {
            allowed
        }
        _ if integer => "an integer".into(),
        _ => "a number".into(),
    }
}

/// Checks each value's type against the default set's: one error naming the field and what it
/// allows. An integer in a float field is taken as that number.
fn check_types(section: &str, t: &mut toml::Table, file: &str) -> Result<(), ConfigError> {
    let defaults: toml::Table = super::DEFAULT_TOML.parse().expect("the built-in config parses");
    let Some(def) = defaults.get(section).and_then(|v| v.as_table()) else { return Ok(()) };
    for (key, value) in t.iter_mut() {
        let Some(d) = def.get(key) else { continue };
        let field = format!("{section}.{}", clean(key));
        let wrong = |expected: &str| ConfigError::Field {
            file: file.to_string(),
            field: field.clone(),
            reason: format!("expected {expected}, found {}", kind(value)),
        };
        match (d, &*value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => *value = toml::Value::Float(*i as f64),
            (toml::Value::Float(_), toml::Value::Float(_)) => {}
            (toml::Value::Float(_), _) => {
                return Err(wrong(&format!("a number: allowed {}", allowed(section, key, false))));
            }
            (toml::Value::Integer(_), toml::Value::Integer(i)) if u32::try_from(*i).is_err() => {
                return Err(ConfigError::OutOfRange {
                    file: file.to_string(),
                    field,
                    value: i.to_string(),
                    allowed: allowed(section, key, true),
                });
            }
            (toml::Value::Integer(_), toml::Value::Integer(_)) => {}
            (toml::Value::Integer(_), _) => {
                return Err(wrong(&format!("an integer: allowed {}", allowed(section, key, true))));
            }
            (toml::Value::Boolean(_), toml::Value::Boolean(_)) => {}
            (toml::Value::Boolean(_), _) => return Err(wrong("true or false")),
            (toml::Value::String(_), toml::Value::String(_)) => {}
            (toml::Value::String(_), _) => return Err(wrong("a string")),
            _ => {}
        }
    }
    Ok(())
}

/// Deserialises one section into its own type, to get that section's error.
fn check_section(name: &str, single: toml::Table) -> Result<(), toml::de::Error> {
    use super::*;
    let value = toml::Value::Table(single);
    fn one<T: serde::de::DeserializeOwned>(v: toml::Value, name: &str) -> Result<(), toml::de::Error> {
        let toml::Value::Table(mut t) = v else { unreachable!("built as a table") };
        let inner = t.remove(name).expect("section present");
        inner.try_into::<T>().map(|_| ())
    }
    match name {
        "supply" => one::<Supply>(value, name),
        "motor" => one::<Motor>(value, name),
        "coupling" => one::<Coupling>(value, name),
        "shaft" => one::<Shaft>(value, name),
        "gearbox" => one::<Gearbox>(value, name),
        "chain" => one::<Chain>(value, name),
        "material" => one::<Material>(value, name),
        "resistance" => one::<Resistance>(value, name),
        "transducers" => one::<Transducers>(value, name),
        "numerics" => one::<Numerics>(value, name),
        "protection" => one::<Protection>(value, name),
        "breaker" => one::<Breaker>(value, name),
        "sequencer" => one::<Sequencer>(value, name),
        "sprocket" => one::<Sprocket>(value, name),
        _ => Ok(()),
    }
}

/// Applies `section.key=value` to the table; the field must already exist.
fn apply_override(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let err = |reason: String| ConfigError::Override { arg: arg.to_string(), reason };
    let (path, raw) = arg.split_once('=').ok_or_else(|| err("expected section.key=value".into()))?;
    let (section, key) =
        path.trim().split_once('.').ok_or_else(|| err("expected section.key=value".into()))?;
    let slot = table
        .get_mut(section)
        .and_then(|s| s.as_table_mut())
        .ok_or_else(|| err(format!("unknown section `{section}`")))?;
    let old = slot.get(key).ok_or_else(|| err(format!("unknown field `{key}` in [{section}]")))?;
    let value =
        parse_value(raw.trim(), old).ok_or_else(|| err(format!("`{}` is not a TOML value", raw.trim())))?;
    slot.insert(key.to_string(), value);
    Ok(())
}

/// Parses a TOML value; a bare word stands for a string, and an integer for a float field.
/// `None` when `raw` is no TOML value.
fn parse_value(raw: &str, old: &toml::Value) -> Option<toml::Value> {
    let parsed: Result<toml::Table, _> = format!("v = {raw}").parse();
    let value = match parsed {
        Ok(mut t) => t.remove("v").expect("key v"),
        Err(_) if old.is_str() => toml::Value::String(raw.to_string()),
        Err(_) => return None,
    };
    Some(match (&value, old) {
        (toml::Value::Integer(i), toml::Value::Float(_)) => toml::Value::Float(*i as f64),
        _ => value,
    })
}

/// One line from toml's multi-line error: "line L, column C: message".
fn one_line_toml_error(e: &toml::de::Error, text: &str) -> String {
    let msg = clean(e.message().trim());
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_TOML;

    fn load(text: &str, overrides: &[&str]) -> Result<Params, ConfigError> {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        load_with_overrides(text, "t.toml", &o)
    }

    #[test]
    fn default_loads() {
        let p = load(DEFAULT_TOML, &[]).unwrap();
        assert_eq!(p.chain.nodes_per_tendon, 25);
    }

    #[test]
    fn unknown_field_names_section_and_field() {
        let text = DEFAULT_TOML.replace("[shaft]\n", "[shaft]\nbogus_n = 1.0\n");
        let e = load(&text, &[]).unwrap_err().to_string();
        assert!(e.contains("t.toml") && e.contains("shaft") && e.contains("bogus_n"), "{e}");
    }

    #[test]
    fn missing_field_is_named() {
        let text = DEFAULT_TOML.replace("stiffness_nm_per_rad = 2100.0\n", "");
        let e = load(&text, &[]).unwrap_err().to_string();
        assert!(e.contains("shaft") && e.contains("stiffness_nm_per_rad"), "{e}");
    }

    #[test]
    fn wrong_type_is_named() {
        let text = DEFAULT_TOML.replace("ratio = 13.0", "ratio = \"thirteen\"");
        let e = load(&text, &[]).unwrap_err().to_string();
        assert!(e.contains("gearbox"), "{e}");
    }

    #[test]
    fn syntax_error_gives_line() {
        let e = load("[supply\n", &[]).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        assert!(!e.contains('\n'));
    }

    #[test]
    fn empty_file_is_refused() {
        let e = load("", &[]).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
    }

    #[test]
    fn overrides_apply_and_validate() {
        let p = load(DEFAULT_TOML, &["chain.nodes_per_tendon=10", "gearbox.ratio=12"]).unwrap();
        assert_eq!(p.chain.nodes_per_tendon, 10);
        assert_eq!(p.gearbox.ratio, 12.0);
        let e = load(DEFAULT_TOML, &["gearbox.ratio=-1"]).unwrap_err().to_string();
        assert!(e.contains("gearbox.ratio = -1") && e.contains("allowed"), "{e}");
        let e = load(DEFAULT_TOML, &["gearbox.nope=1"]).unwrap_err().to_string();
        assert!(e.contains("unknown field `nope`"), "{e}");
        let e = load(DEFAULT_TOML, &["gearbox.ratio=nan"]).unwrap_err().to_string();
        assert!(e.contains("gearbox.ratio = NaN"), "{e}");
        let p = load(DEFAULT_TOML, &["protection.overload_model=definite-time"]).unwrap();
        assert_eq!(p.protection.overload_model, super::super::OverloadModel::DefiniteTime);
    }

    #[test]
    fn a_file_without_the_newer_fields_means_no_slack_and_no_polygon() {
        let old = DEFAULT_TOML
            .replace("slack = false", "")
            .replace("mesh_teeth = 57", "")
            .replace("[sprocket]", "")
            .replace("teeth = 7", "")
            .replace("polygon = false", "");
        let p = load(&old, &[]).unwrap();
        assert_eq!(p, load(DEFAULT_TOML, &[]).unwrap());
        assert!(!p.chain.slack && !p.sprocket.polygon && p.sprocket.teeth == 7);
        // An override reaches a field the file left out.
        let p = load(&old, &["sprocket.polygon=true", "chain.slack=true"]).unwrap();
        assert!(p.sprocket.polygon && p.chain.slack);
    }

    #[test]
    fn bad_slack_and_sprocket_values_are_one_line_errors() {
        let cases = [
            (
                DEFAULT_TOML.replace("slack = false", "slack = 3"),
                "chain.slack: expected true or false, found an integer (3)",
            ),
            (
                DEFAULT_TOML.replace("teeth = 7", "teeth = 2"),
                "sprocket.teeth = 2 is out of range: allowed an integer 3 ≤ x ≤ 60",
            ),
            (DEFAULT_TOML.replace("teeth = 7", "teeth = 7.5"), "sprocket.teeth"),
            (DEFAULT_TOML.replace("polygon = false", "polygon = \"yes\""), "sprocket.polygon"),
            (
                DEFAULT_TOML.replace("[sprocket]\n", "[sprocket]\npitch_m = 0.1\n"),
                "sprocket: unknown field `pitch_m`",
            ),
        ];
        for (text, want) in cases {
            let e = load(&text, &[]).unwrap_err().to_string();
            assert!(e.starts_with("t.toml: ") && e.contains(want) && !e.contains('\n'), "{e}");
        }
        let e = load(DEFAULT_TOML, &["sprocket.teeth=61"]).unwrap_err().to_string();
        assert!(e.contains("sprocket.teeth = 61 is out of range"), "{e}");
    }
}

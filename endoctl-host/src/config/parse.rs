//! TOML text → [`RawStation`], with every error placed: a syntax error by line and column, a
//! schema error (unknown key, missing key, wrong type, wrong array length, unknown `kind`) by
//! its key path, tracked through serde by `serde_path_to_error`, and its line.

use serde_path_to_error::{Path, Segment};

use super::error::{ConfigError, Key};
use super::file::RawStation;

/// Parses the station file's text into its raw tables.
pub(crate) fn parse(text: &str) -> Result<RawStation, ConfigError> {
    let de = toml::Deserializer::parse(text).map_err(|e| syntax(text, &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = key_of(e.path(), e.inner().message());
        let inner = e.into_inner();
        ConfigError::Schema {
            key,
            line: inner.span().map(|s| line_col(text, s.start).0),
            message: inner.message().to_owned(),
        }
    })
}

fn syntax(text: &str, e: &toml::de::Error) -> ConfigError {
    let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
    ConfigError::Syntax {
        line,
        column,
        message: e.message().trim().to_owned(),
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The key a deserializer error is about: the last map key of the path (with the array
/// indices after it) in the table of the map keys before it. A missing or unknown key inside a
/// table that the path ends at is named from the message, as is the tag of `[devices.ft]`
/// (its variants are chosen by `kind`, so the path ends at the table).
fn key_of(path: &Path, message: &str) -> Key {
    let mut table: Vec<String> = Vec::new();
    let mut name = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Map { key } => {
                if !name.is_empty() {
                    table.push(std::mem::take(&mut name));
                }
                name.clone_from(key);
            }
            Segment::Seq { index } => name.push_str(&format!("[{index}]")),
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    let quoted = |prefix: &str| {
        message
            .strip_prefix(prefix)
            .and_then(|rest| rest.split('`').next())
            .map(str::to_owned)
    };
    let inner = quoted("missing field `")
        .or_else(|| quoted("unknown field `").filter(|field| *field != name))
        .or_else(|| {
            (message.starts_with("unknown variant") && name != "kind").then(|| "kind".to_owned())
        });
    if let Some(field) = inner {
        if !name.is_empty() {
            table.push(name);
        }
        name = field;
    }
    Key::new(table.join("."), name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_columns_are_one_based() {
        assert_eq!(line_col("a\nbc = 1", 0), (1, 1));
        assert_eq!(line_col("a\nbc = 1", 4), (2, 3));
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let e = parse("[station]\nname = \n").err().unwrap();
        match e {
            ConfigError::Syntax { line, .. } => assert_eq!(line, 2),
            other => panic!("{other}"),
        }
    }
}

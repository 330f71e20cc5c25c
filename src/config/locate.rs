//! Finds where a key sits in TOML text, so that validation errors can name a line.
//! A light scanner over `[table]` headers and `key =` lines (enough for config files),
//! and the strict TOML reader whose errors it locates.

use crate::error::{Error, Location, Result};

/// 1-based line number of a byte offset.
pub fn line_of_offset(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())].matches('\n').count() + 1
}

/// The table a header line opens (`[a.b]` → "a.b", `[[a]]` → "a"), if it is one.
fn header(line: &str) -> Option<String> {
    let t = line.trim();
    let inner = t
        .strip_prefix("[[")
        .and_then(|s| s.split("]]").next())
        .or_else(|| t.strip_prefix('[').and_then(|s| s.split(']').next()))?;
    Some(
        inner
            .split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join("."),
    )
}

/// The key a `key = value` line assigns (dotted keys kept), if it is one.
fn assigned_key(line: &str) -> Option<String> {
    let t = line.trim();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let (k, _) = t.split_once('=')?;
    let k = k.trim().trim_matches('"');
    if k.is_empty() || k.contains(char::is_whitespace) {
        return None;
    }
    Some(k.to_string())
}

/// The full dotted key assigned on `line` (1-based), with its table prefix.
pub fn key_at_line(src: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    for (i, l) in src.lines().enumerate() {
        if let Some(h) = header(l) {
            table = h;
        }
        if i + 1 == line {
            if let Some(h) = header(l) {
                return Some(h);
            }
            let k = assigned_key(l)?;
            return Some(if table.is_empty() {
                k
            } else {
                format!("{table}.{k}")
            });
        }
    }
    None
}

/// The 1-based line where the dotted key `path` is assigned, or failing that the line of its
/// nearest enclosing table or inline-table key (the place a user would add it).
pub fn line_of_key(src: &str, path: &str) -> Option<usize> {
    let mut best: Option<(usize, usize)> = None; // (matched prefix length, line)
    let mut table = String::new();
    for (i, l) in src.lines().enumerate() {
        let candidate = if let Some(h) = header(l) {
            table = h.clone();
            Some(h)
        } else {
            assigned_key(l).map(|k| {
                if table.is_empty() {
                    k
                } else {
                    format!("{table}.{k}")
                }
            })
        };
        if let Some(c) = candidate {
            let matched = if c == path {
                usize::MAX
            } else if path.starts_with(&c) && path[c.len()..].starts_with('.') {
                c.len()
            } else {
                0
            };
            if matched > 0 && best.is_none_or(|(m, _)| matched > m) {
                best = Some((matched, i + 1));
            }
        }
    }
    best.map(|(_, line)| line)
}

/// Deserializes TOML strictly, turning parser and type errors into one-line errors with line and key.
pub fn parse_toml<T: serde::de::DeserializeOwned>(src: &str, file: &str) -> Result<T> {
    toml::from_str::<T>(src).map_err(|e| {
        let mut err = Error::input(file, e.message().to_string());
        if let Some(span) = e.span() {
            let line = line_of_offset(src, span.start);
            err = err.at(Location::Line(line));
            if let Some(key) = key_at_line(src, line) {
                err = err.field(key);
            }
        }
        err
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "name = \"x\"\n[network]\nrows = 64\nkernel = 5\n\n[target]\npart = \"a\"\n[target.budget_pct]\ndsp = 90\n";

    #[test]
    fn finds_keys_in_tables() {
        assert_eq!(line_of_key(SRC, "network.kernel"), Some(4));
        assert_eq!(line_of_key(SRC, "name"), Some(1));
        assert_eq!(line_of_key(SRC, "target.budget_pct.dsp"), Some(9));
    }

    #[test]
    fn missing_key_points_at_its_table() {
        assert_eq!(line_of_key(SRC, "network.cols"), Some(2));
        assert_eq!(line_of_key(SRC, "target.budget_pct.lut"), Some(8));
        assert_eq!(line_of_key(SRC, "accelerator.x"), None);
    }

    #[test]
    fn key_at_line_is_dotted() {
        assert_eq!(key_at_line(SRC, 4).as_deref(), Some("network.kernel"));
        assert_eq!(key_at_line(SRC, 8).as_deref(), Some("target.budget_pct"));
        assert_eq!(line_of_offset(SRC, 0), 1);
    }
}

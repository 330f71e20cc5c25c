//! The library's one error type: every failure a user can cause names the file,
//! where in it, the field and the problem, on one line.

use std::fmt;

/// Where in an input a problem sits: a TOML line, a byte offset in a scan, an array name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    Line(usize),
    Byte(u64),
    Array(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(b) => write!(f, "byte offset {b}"),
            Location::Array(a) => write!(f, "array `{a}`"),
        }
    }
}

/// Every error the library returns. `main` prints it as one line and exits with 2.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad content in an input (a config, a scan, a weight file, a sweep).
    #[error("{}", render_input(file, location.as_ref(), field.as_deref(), message))]
    Input {
        file: String,
        location: Option<Location>,
        field: Option<String>,
        message: String,
    },
    /// The operating system refused a read or a write.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// A parameter combination or request that cannot be carried out (no file involved).
    #[error("{0}")]
    Invalid(String),
}

fn render_input(
    file: &str,
    location: Option<&Location>,
    field: Option<&str>,
    message: &str,
) -> String {
    let mut s = String::from(file);
    if let Some(l) = location {
        s.push_str(&format!(": {l}"));
    }
    if let Some(f) = field {
        s.push_str(&format!(": `{f}`"));
    }
    s.push_str(": ");
    // One line, whatever the underlying message holds.
    s.push_str(&message.split_whitespace().collect::<Vec<_>>().join(" "));
    s
}

impl Error {
    /// An input error in `file` with no location or field yet.
    pub fn input(file: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input {
            file: file.into(),
            location: None,
            field: None,
            message: message.into(),
        }
    }

    /// Adds (or replaces) the location of an input error; other errors pass through.
    pub fn at(mut self, loc: Location) -> Self {
        if let Error::Input { location, .. } = &mut self {
            *location = Some(loc);
        }
        self
    }

    /// Adds (or replaces) the field of an input error; other errors pass through.
    pub fn field(mut self, name: impl Into<String>) -> Self {
        if let Error::Input { field, .. } = &mut self {
            *field = Some(name.into());
        }
        self
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_error_is_one_line_with_file_line_and_field() {
        let e = Error::input("a.toml", "must be odd,\n  got 4")
            .at(Location::Line(7))
            .field("network.kernel");
        assert_eq!(
            e.to_string(),
            "a.toml: line 7: `network.kernel`: must be odd, got 4"
        );
    }

    #[test]
    fn byte_offsets_render() {
        let e = Error::input("s.bin", "NaN value").at(Location::Byte(48));
        assert_eq!(e.to_string(), "s.bin: byte offset 48: NaN value");
    }
}

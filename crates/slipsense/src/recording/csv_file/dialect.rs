//! CSV reading options (INTERFACES.md, "Recording"; issue 9, "CSV and text as DAQ software writes
//! them"): the delimiter, the decimal separator, lines to skip, the header row and the comment
//! character, each detected from the file unless set. They come from a channel map's `[csv]`
//! table or the command line (which wins, see [`CsvOptions::overridden_by`]).
//!
//! | key          | values                                           | default                     |
//! |--------------|--------------------------------------------------|-----------------------------|
//! | `delimiter`  | `auto`, one ASCII character (`,` `;` `\|`...), `tab`, `whitespace` (runs of spaces/tabs) | `auto`: sniffed among comma, semicolon, tab, `\|`, whitespace |
//! | `decimal`    | `auto`, `.`, `,`                                 | `auto`: `,` only if the numbers need it |
//! | `skip`       | lines dropped at the start, `0..=1000000`        | `0`                         |
//! | `header_row` | `auto`, `none` (columns named `1`, `2`...), a 1-based line number | `auto`: the line above the data (above a units row) |
//! | `comment`    | one ASCII character, or `""` for none            | `#`                         |

use std::path::Path;

use crate::recording::RecordingError;

/// The field delimiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Delimiter {
    /// Sniffed from the file (comma, semicolon, tab, `|` or whitespace).
    #[default]
    Auto,
    /// One ASCII byte (`,`, `;`, `\t`, `|`...).
    Byte(u8),
    /// Runs of spaces and tabs (fixed-width text exports); leading blanks are ignored.
    Whitespace,
}

/// The decimal separator of the numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Decimal {
    /// `,` when the sniffed numbers need it (`0,25`), else `.`.
    #[default]
    Auto,
    /// `1.5`
    Point,
    /// `1,5` (European exports; the delimiter is then not a comma).
    Comma,
}

/// Where the column names are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeaderRow {
    /// The last text line above the first data line (above a units row, if there is one).
    #[default]
    Auto,
    /// No names: columns are called `1`, `2`, ... (name them so in the channel map).
    None,
    /// This line, 1-based, counting every line of the file.
    Line(usize),
}

/// The most lines `skip` may drop (a bound, so a typo cannot ask for a scan of the whole file).
pub const MAX_SKIP: usize = 1_000_000;

/// How to read a delimited text recording. [`Default`] detects everything (see the module docs
/// for each key's values and default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CsvOptions {
    /// Field delimiter; default [`Delimiter::Auto`].
    pub delimiter: Delimiter,
    /// Decimal separator; default [`Decimal::Auto`].
    pub decimal: Decimal,
    /// Lines dropped at the start before anything is looked at, `0..=`[`MAX_SKIP`]; default 0.
    pub skip: usize,
    /// Line of the column names; default [`HeaderRow::Auto`].
    pub header_row: HeaderRow,
    /// Lines starting with this byte (after blanks) are comments, anywhere in the file; `None`
    /// for no comments. Default `Some(b'#')`.
    pub comment: Option<u8>,
}

impl Default for CsvOptions {
    fn default() -> Self {
        CsvOptions {
            delimiter: Delimiter::Auto,
            decimal: Decimal::Auto,
            skip: 0,
            header_row: HeaderRow::Auto,
            comment: Some(b'#'),
        }
    }
}

/// Options given on the command line: each `Some` replaces the map's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CsvOverrides {
    /// `--delimiter`.
    pub delimiter: Option<Delimiter>,
    /// `--decimal`.
    pub decimal: Option<Decimal>,
    /// `--skip`.
    pub skip: Option<usize>,
    /// `--header-row`.
    pub header_row: Option<HeaderRow>,
    /// `--comment`.
    pub comment: Option<Option<u8>>,
}

/// Bytes that cannot delimit fields: they occur in numbers, quotes or line ends.
fn bad_delimiter(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b'+' | b'"' | b'\n' | b'\r') || !b.is_ascii()
}

impl Delimiter {
    /// Parse `auto`, `tab`, `whitespace`/`space`, `\t`, or one ASCII punctuation character.
    pub fn parse(s: &str) -> Result<Delimiter, String> {
        let d = match s {
            "auto" => Delimiter::Auto,
            "tab" | "\\t" | "\t" => Delimiter::Byte(b'\t'),
            "whitespace" | "space" | " " => Delimiter::Whitespace,
            _ => match s.as_bytes() {
                [b] if !bad_delimiter(*b) => Delimiter::Byte(*b),
                _ => {
                    return Err(format!(
                        "delimiter {s:?}: expected auto, tab, whitespace or one ASCII character that cannot \
                         occur in a number (e.g. , ; |)"
                    ))
                }
            },
        };
        Ok(d)
    }

    /// How the delimiter is written in messages: `,` `;` `tab` `whitespace`.
    pub fn describe(self) -> String {
        match self {
            Delimiter::Auto => "auto".into(),
            Delimiter::Byte(b'\t') => "tab".into(),
            Delimiter::Byte(b) => (b as char).to_string(),
            Delimiter::Whitespace => "whitespace".into(),
        }
    }
}

impl Decimal {
    /// Parse `auto`, `.` (or `point`), `,` (or `comma`).
    pub fn parse(s: &str) -> Result<Decimal, String> {
        match s {
            "auto" => Ok(Decimal::Auto),
            "." | "point" => Ok(Decimal::Point),
            "," | "comma" => Ok(Decimal::Comma),
            _ => Err(format!("decimal {s:?}: expected auto, . or ,")),
        }
    }
}

impl HeaderRow {
    /// Parse `auto`, `none`, or a 1-based line number.
    pub fn parse(s: &str) -> Result<HeaderRow, String> {
        match s {
            "auto" => Ok(HeaderRow::Auto),
            "none" => Ok(HeaderRow::None),
            _ => match s.parse::<usize>() {
                Ok(n) if n >= 1 => Ok(HeaderRow::Line(n)),
                _ => Err(format!("header_row {s:?}: expected auto, none or a line number from 1")),
            },
        }
    }
}

impl CsvOptions {
    /// Parse `skip`: a count of lines, `0..=`[`MAX_SKIP`].
    pub fn parse_skip(s: &str) -> Result<usize, String> {
        match s.parse::<usize>() {
            Ok(n) if n <= MAX_SKIP => Ok(n),
            _ => Err(format!("skip {s:?}: expected a number of lines from 0 to {MAX_SKIP}")),
        }
    }

    /// Parse `comment`: one ASCII character, or empty for none.
    pub fn parse_comment(s: &str) -> Result<Option<u8>, String> {
        match s.as_bytes() {
            [] => Ok(None),
            [b] if b.is_ascii_punctuation() && !matches!(b, b'.' | b'-' | b'+' | b'"') => Ok(Some(*b)),
            _ => Err(format!("comment {s:?}: expected one ASCII punctuation character (e.g. #), or \"\" for none")),
        }
    }
}

impl CsvOptions {
    /// Check the options together: the delimiter, decimal separator and comment character are
    /// distinct, `skip` is within [`MAX_SKIP`], and a header line is not among the skipped ones.
    pub fn validate(&self) -> Result<(), String> {
        if let Delimiter::Byte(b) = self.delimiter {
            if bad_delimiter(b) && b != b'\t' {
                return Err(format!("delimiter {:?} cannot delimit fields", b as char));
            }
            if b == b',' && self.decimal == Decimal::Comma {
                return Err("delimiter , with decimal ,: one of them must change (e.g. delimiter ;)".into());
            }
            if Some(b) == self.comment {
                return Err(format!("delimiter and comment are both {:?}", b as char));
            }
        }
        if self.decimal == Decimal::Comma && self.comment == Some(b',') {
            return Err("decimal and comment are both ','".into());
        }
        if self.skip > MAX_SKIP {
            return Err(format!("skip {}: at most {MAX_SKIP} lines", self.skip));
        }
        if let HeaderRow::Line(n) = self.header_row {
            if n == 0 {
                return Err("header_row 0: lines count from 1 (use none for no header)".into());
            }
            if n <= self.skip {
                return Err(format!("header_row {n} is among the {} skipped lines", self.skip));
            }
        }
        Ok(())
    }

    /// These options with every value the command line gave replaced (the command line wins),
    /// validated.
    pub fn overridden_by(&self, o: &CsvOverrides) -> Result<CsvOptions, String> {
        let out = CsvOptions {
            delimiter: o.delimiter.unwrap_or(self.delimiter),
            decimal: o.decimal.unwrap_or(self.decimal),
            skip: o.skip.unwrap_or(self.skip),
            header_row: o.header_row.unwrap_or(self.header_row),
            comment: o.comment.unwrap_or(self.comment),
        };
        out.validate()?;
        Ok(out)
    }
}

/// Parse a channel map's `[csv]` table (keys in the module docs; any other key is an error).
/// Numbers may be written as TOML integers or strings; `path` names the map in errors.
pub fn options_from_toml(table: &toml::Table, path: &Path) -> Result<CsvOptions, RecordingError> {
    let bad = |what: String| RecordingError::Malformed { path: path.to_path_buf(), what: format!("[csv] {what}") };
    let mut o = CsvOptions::default();
    for (key, value) in table {
        let text = match value {
            toml::Value::String(s) => s.clone(),
            toml::Value::Integer(i) => i.to_string(),
            other => return Err(bad(format!("{key} = {other}: expected a string or a number"))),
        };
        match key.as_str() {
            "delimiter" => o.delimiter = Delimiter::parse(&text).map_err(bad)?,
            "decimal" => o.decimal = Decimal::parse(&text).map_err(bad)?,
            "skip" => o.skip = CsvOptions::parse_skip(&text).map_err(bad)?,
            "header_row" => o.header_row = HeaderRow::parse(&text).map_err(bad)?,
            "comment" => o.comment = CsvOptions::parse_comment(&text).map_err(bad)?,
            _ => {
                return Err(bad(format!("{key}: unknown key (expected delimiter, decimal, skip, header_row, comment)")))
            }
        }
    }
    o.validate().map_err(bad)?;
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toml(text: &str) -> Result<CsvOptions, RecordingError> {
        let t: toml::Table = toml::from_str(text).unwrap();
        options_from_toml(&t, Path::new("m.toml"))
    }

    #[test]
    fn every_key_parses_and_defaults_detect() {
        assert_eq!(toml("").unwrap(), CsvOptions::default());
        let o = toml("delimiter = \";\"\ndecimal = \",\"\nskip = 3\nheader_row = 5\ncomment = \"%\"\n").unwrap();
        assert_eq!(
            o,
            CsvOptions {
                delimiter: Delimiter::Byte(b';'),
                decimal: Decimal::Comma,
                skip: 3,
                header_row: HeaderRow::Line(5),
                comment: Some(b'%')
            }
        );
        assert_eq!(toml("delimiter = \"tab\"").unwrap().delimiter, Delimiter::Byte(b'\t'));
        assert_eq!(toml("delimiter = \"whitespace\"").unwrap().delimiter, Delimiter::Whitespace);
        assert_eq!(toml("header_row = \"none\"").unwrap().header_row, HeaderRow::None);
        assert_eq!(toml("comment = \"\"").unwrap().comment, None);
        // Just inside the ranges.
        assert_eq!(toml("skip = 1000000").unwrap().skip, MAX_SKIP);
        assert_eq!(toml("header_row = 1").unwrap().header_row, HeaderRow::Line(1));
    }

    #[test]
    fn bad_values_are_errors_naming_the_key() {
        for bad in [
            "delimiter = \"ab\"",
            "delimiter = \"5\"",
            "delimiter = \".\"",
            "decimal = \";\"",
            "skip = -1",
            "skip = 1000001",
            "header_row = 0",
            "comment = \"ab\"",
            "quote = \"'\"",
            "skip = 1.5",
            "delimiter = \",\"\ndecimal = \",\"",
            "skip = 4\nheader_row = 4",
            "delimiter = \";\"\ncomment = \";\"",
        ] {
            let e = toml(bad).unwrap_err().to_string();
            assert!(e.starts_with("m.toml: [csv] "), "{bad}: {e}");
        }
    }

    #[test]
    fn the_command_line_wins() {
        let map = toml("delimiter = \";\"\nskip = 2").unwrap();
        let cli = CsvOverrides { delimiter: Some(Delimiter::Auto), skip: None, ..Default::default() };
        let o = map.overridden_by(&cli).unwrap();
        assert_eq!((o.delimiter, o.skip), (Delimiter::Auto, 2));
        let clash = CsvOverrides { header_row: Some(HeaderRow::Line(2)), ..Default::default() };
        assert!(map.overridden_by(&clash).is_err());
    }
}

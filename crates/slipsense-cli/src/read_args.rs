//! The options of every command that reads recordings: how CSV and other delimited text is read
//! (issue 9; `slipsense::recording::CsvOptions`). Each flag overrides the channel map's `[csv]`
//! table; left out, the map's value (or detection) stands. Flatten [`ReadArgs`] into a command's
//! arguments and apply it to a loaded map with [`ReadArgs::over`].

use std::path::Path;

use anyhow::{Context, Result};
use clap::Args;

use slipsense::recording::{ChannelMap, CsvOptions, CsvOverrides, Decimal, Delimiter, HeaderRow};

/// `--delimiter`, `--decimal`, `--skip`, `--header-row`.
#[derive(Args, Debug, Clone, Default)]
pub struct ReadArgs {
    /// CSV field delimiter: auto (sniffed: comma, semicolon, tab, |, whitespace), tab,
    /// whitespace, or one character such as ; or | [default: the map's [csv] delimiter, or auto]
    #[arg(long, value_name = "DELIM", value_parser = Delimiter::parse)]
    pub delimiter: Option<Delimiter>,
    /// CSV decimal separator: auto (`,` when the numbers need it), . or , [default: the map's,
    /// or auto]
    #[arg(long, value_name = "SEP", value_parser = Decimal::parse)]
    pub decimal: Option<Decimal>,
    /// Lines to drop at the start of a CSV file before its header is looked for [default: the
    /// map's, or 0]
    #[arg(long, value_name = "N", value_parser = CsvOptions::parse_skip)]
    pub skip: Option<usize>,
    /// The line (1-based, counting every line) of a CSV file's column names, none (columns are
    /// named 1, 2, ...) or auto [default: the map's, or auto]
    #[arg(long, value_name = "LINE", value_parser = HeaderRow::parse)]
    pub header_row: Option<HeaderRow>,
}

impl ReadArgs {
    /// The flags as overrides of a map's `[csv]` table.
    pub fn overrides(&self) -> CsvOverrides {
        CsvOverrides {
            delimiter: self.delimiter,
            decimal: self.decimal,
            skip: self.skip,
            header_row: self.header_row,
            comment: None,
        }
    }

    /// The channel map at `channels` (or the identity), with these flags over its `[csv]` table.
    #[cfg(test)]
    fn channel_map(&self, channels: Option<&Path>) -> Result<ChannelMap> {
        let map = match channels {
            Some(p) => ChannelMap::load(p)?,
            None => ChannelMap::default(),
        };
        self.over(map, channels)
    }

    /// `map` (loaded from `channels`, if given) with these flags over its `[csv]` table.
    pub fn over(&self, map: ChannelMap, channels: Option<&Path>) -> Result<ChannelMap> {
        let csv = map.csv().overridden_by(&self.overrides()).map_err(anyhow::Error::msg).with_context(|| {
            let from = channels.map(|p| format!(" over {}", p.display())).unwrap_or_default();
            format!("the CSV options --delimiter/--decimal/--skip/--header-row{from}")
        })?;
        Ok(map.with_csv(csv)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        read: ReadArgs,
    }

    #[test]
    fn flags_parse_and_override_the_map() {
        let cli = Cli::try_parse_from(["x", "--delimiter", ";", "--decimal", ",", "--skip", "2", "--header-row", "4"]);
        let r = cli.unwrap().read;
        let map = r.channel_map(None).unwrap();
        let o = map.csv();
        assert_eq!(
            (o.delimiter, o.decimal, o.skip, o.header_row),
            (Delimiter::Byte(b';'), Decimal::Comma, 2, HeaderRow::Line(4))
        );
        assert!(Cli::try_parse_from(["x", "--delimiter", "ab"]).is_err());
        assert!(Cli::try_parse_from(["x", "--header-row", "0"]).is_err());
        // Together invalid: the header among the skipped lines.
        let r = Cli::try_parse_from(["x", "--skip", "4", "--header-row", "3"]).unwrap().read;
        let e = r.channel_map(None).unwrap_err();
        assert!(format!("{e:#}").contains("header_row 3 is among the 4 skipped lines"), "{e:#}");
        // Left out, the map's value stands; given, the flag wins.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.toml");
        std::fs::write(&p, "[csv]\ndelimiter = \"tab\"\nskip = 1\n").unwrap();
        let r = Cli::try_parse_from(["x", "--skip", "0"]).unwrap().read;
        let o = *r.channel_map(Some(&p)).unwrap().csv();
        assert_eq!((o.delimiter, o.skip), (Delimiter::Byte(b'\t'), 0));
    }
}

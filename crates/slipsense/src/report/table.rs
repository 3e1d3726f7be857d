//! Result tables (paper Table II: NRMS (%) per data set, estimation method and input set), whose
//! cells may pair our value with the paper's published one.
//!
//! A [`Table`] is a caption, a header row and body rows of [`Cell`]s. It renders to an HTML
//! `<table>` ([`Table::to_html`], text escaped) and to a GitHub-flavoured Markdown table
//! ([`Table::to_markdown`], `|` escaped), where a [`Cell::Compare`] reads `ours (paper: theirs)`
//! and a [`Cell::Fit`] also says what the fit did, e.g. `5.42 (paper: 2.17) · 10 steps†`, with
//! [`STEP_LIMIT_MARK`] on a fit that stopped at its step limit.

use super::html::escape;

/// One table cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Plain text.
    Text(String),
    /// Our value next to the paper's.
    Compare {
        /// Our value, formatted.
        ours: String,
        /// The paper's value, formatted.
        paper: String,
    },
    /// Our value from a fit (or fits), the paper's where it has one, what the fit did (e.g.
    /// `23389 steps`), and whether it stopped at its step limit (then [`STEP_LIMIT_MARK`] follows).
    Fit {
        /// Our value, formatted.
        ours: String,
        /// The paper's value, formatted, where the paper gives one.
        paper: Option<String>,
        /// What the fit did, e.g. `23389 steps`.
        detail: Option<String>,
        /// Whether the fit stopped at its step limit before its convergence criterion.
        at_limit: bool,
    },
}

/// The mark after a [`Cell::Fit`] whose fit stopped at its step limit (ANN `stepmax`).
pub const STEP_LIMIT_MARK: &str = "†";

impl Cell {
    /// A plain text cell.
    pub fn text(s: impl Into<String>) -> Self {
        Cell::Text(s.into())
    }

    /// Our value with the paper's.
    pub fn compare(ours: impl Into<String>, paper: impl Into<String>) -> Self {
        Cell::Compare { ours: ours.into(), paper: paper.into() }
    }

    /// A number with `decimals` decimals; non-finite values read `–`.
    pub fn number(v: f64, decimals: usize) -> Self {
        Cell::Text(fmt_number(v, decimals))
    }

    /// Our number with the paper's, both with `decimals` decimals.
    pub fn compare_numbers(ours: f64, paper: f64, decimals: usize) -> Self {
        Cell::Compare { ours: fmt_number(ours, decimals), paper: fmt_number(paper, decimals) }
    }

    /// The cell as plain text: `ours (paper: theirs)` for a comparison, then for a fit
    /// ` · detail` and [`STEP_LIMIT_MARK`] if it stopped at its step limit.
    pub fn plain(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Compare { ours, paper } => format!("{ours} (paper: {paper})"),
            Cell::Fit { ours, paper, detail, at_limit } => {
                let mut s = ours.clone();
                if let Some(p) = paper {
                    s.push_str(&format!(" (paper: {p})"));
                }
                if let Some(d) = detail {
                    s.push_str(&format!(" · {d}"));
                }
                if *at_limit {
                    s.push_str(STEP_LIMIT_MARK);
                }
                s
            }
        }
    }

    fn html(&self) -> String {
        let ours = |o: &str| format!("<span class=\"ours\">{}</span>", escape(o));
        let paper =
            |p: &str| format!(" <span class=\"paper\" title=\"the paper's value\">(paper: {})</span>", escape(p));
        match self {
            Cell::Text(s) => escape(s),
            Cell::Compare { ours: o, paper: p } => ours(o) + &paper(p),
            Cell::Fit { ours: o, paper: p, detail, at_limit } => {
                let mut s = ours(o);
                if let Some(p) = p {
                    s.push_str(&paper(p));
                }
                if let Some(d) = detail {
                    s.push_str(&format!(" <span class=\"detail\">· {}</span>", escape(d)));
                }
                if *at_limit {
                    s.push_str(&format!(
                        "<span class=\"limit\" title=\"stopped at its step limit\">{STEP_LIMIT_MARK}</span>"
                    ));
                }
                s
            }
        }
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Cell::Text(s.to_string())
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::Text(s)
    }
}

/// `v` with `decimals` decimals, or `–` when not finite.
pub fn fmt_number(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "–".to_string()
    }
}

/// A table: caption, header and rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Caption above the table; empty for none.
    pub caption: String,
    /// Column headings.
    pub header: Vec<String>,
    /// Body rows; a row shorter than the header is padded with empty cells.
    pub rows: Vec<Vec<Cell>>,
    /// A note under the table (e.g. "paper values in parentheses, from Table II"); a blank
    /// line (`\n\n`) starts a new paragraph.
    pub note: Option<String>,
}

impl Table {
    /// A table with a caption and headings.
    pub fn new(caption: impl Into<String>, header: Vec<String>) -> Self {
        Table { caption: caption.into(), header, rows: Vec::new(), note: None }
    }

    /// Append a row.
    pub fn row(mut self, cells: Vec<Cell>) -> Self {
        self.rows.push(cells);
        self
    }

    /// Set the note.
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.note = Some(note.into());
        self
    }

    fn width(&self) -> usize {
        self.rows.iter().map(Vec::len).chain(std::iter::once(self.header.len())).max().unwrap_or(0)
    }

    /// The table as an HTML `<table>` (with `<caption>`), all text escaped.
    pub fn to_html(&self) -> String {
        let n = self.width();
        let mut s = String::from("<table>\n");
        if !self.caption.is_empty() {
            s.push_str(&format!("<caption>{}</caption>\n", escape(&self.caption)));
        }
        if !self.header.is_empty() {
            s.push_str("<thead><tr>");
            for i in 0..n {
                let h = self.header.get(i).map(String::as_str).unwrap_or("");
                s.push_str(&format!("<th>{}</th>", escape(h)));
            }
            s.push_str("</tr></thead>\n");
        }
        s.push_str("<tbody>\n");
        for row in &self.rows {
            s.push_str("<tr>");
            for i in 0..n {
                let cell = row.get(i).map(Cell::html).unwrap_or_default();
                s.push_str(&format!("<td>{cell}</td>"));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</tbody>\n</table>\n");
        for para in self.note_paragraphs() {
            s.push_str(&format!("<p class=\"note\">{}</p>\n", escape(para)));
        }
        s
    }

    fn note_paragraphs(&self) -> impl Iterator<Item = &str> {
        self.note.iter().flat_map(|n| n.split("\n\n")).map(str::trim).filter(|p| !p.is_empty())
    }

    /// The table as GitHub-flavoured Markdown (caption in bold above, `|` escaped).
    pub fn to_markdown(&self) -> String {
        let n = self.width();
        let md = |t: &str| t.replace('|', "\\|").replace('\n', " ");
        let mut s = String::new();
        if !self.caption.is_empty() {
            s.push_str(&format!("**{}**\n\n", md(&self.caption)));
        }
        let header: Vec<String> = (0..n).map(|i| md(self.header.get(i).map(String::as_str).unwrap_or(""))).collect();
        s.push_str(&format!("| {} |\n", header.join(" | ")));
        s.push_str(&format!("|{}\n", "---|".repeat(n)));
        for row in &self.rows {
            let cells: Vec<String> = (0..n).map(|i| md(&row.get(i).map(Cell::plain).unwrap_or_default())).collect();
            s.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        for para in self.note_paragraphs() {
            s.push_str(&format!("\n{}\n", md(para)));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        Table::new("Table II <NRMS>", vec!["method".into(), "a_z".into()])
            .row(vec![Cell::text("ANN & co"), Cell::compare_numbers(2.1749, 2.17, 2)])
            .row(vec![Cell::text("RF|x")])
    }

    #[test]
    fn html_escapes_and_pads_short_rows() {
        let h = table().to_html();
        assert!(h.contains("<caption>Table II &lt;NRMS&gt;</caption>"), "{h}");
        assert!(h.contains("<td>ANN &amp; co</td>"));
        assert!(h.contains("<span class=\"ours\">2.17</span> <span class=\"paper\""));
        assert!(h.contains("<tr><td>RF|x</td><td></td></tr>"));
    }

    #[test]
    fn markdown_escapes_pipes_and_reads_compare_cells() {
        let m = table().to_markdown();
        assert!(m.contains("| ANN & co | 2.17 (paper: 2.17) |"), "{m}");
        assert!(m.contains("| RF\\|x |  |"), "{m}");
        assert!(m.contains("|---|---|"));
    }

    #[test]
    fn fit_cells_carry_the_paper_the_steps_and_the_step_limit_mark() {
        let limit = Cell::Fit {
            ours: "5.42".into(),
            paper: Some("2.17".into()),
            detail: Some("10 steps".into()),
            at_limit: true,
        };
        let done = Cell::Fit { ours: "3.10".into(), paper: None, detail: Some("812 steps".into()), at_limit: false };
        assert_eq!(limit.plain(), "5.42 (paper: 2.17) · 10 steps†");
        assert_eq!(done.plain(), "3.10 · 812 steps");
        let t = Table::new("", vec!["a".into(), "b".into()]).row(vec![limit, done]).with_note("one\n\n† two");
        let h = t.to_html();
        assert!(h.contains("<span class=\"paper\" title=\"the paper's value\">(paper: 2.17)</span>"), "{h}");
        assert!(h.contains("· 10 steps</span><span class=\"limit\""), "{h}");
        assert_eq!(h.matches("class=\"limit\"").count(), 1, "{h}");
        assert!(h.contains("<p class=\"note\">one</p>\n<p class=\"note\">† two</p>"), "{h}");
        let m = t.to_markdown();
        assert!(m.contains("| 5.42 (paper: 2.17) · 10 steps† | 3.10 · 812 steps |"), "{m}");
        assert!(m.ends_with("\none\n\n† two\n"), "{m}");
    }

    #[test]
    fn numbers_format_and_non_finite_is_a_dash() {
        assert_eq!(fmt_number(5.4249, 2), "5.42");
        assert_eq!(fmt_number(f64::NAN, 2), "–");
        assert_eq!(Cell::number(f64::INFINITY, 1), Cell::Text("–".into()));
    }
}

//! The self-contained HTML report: one `index.html` holding the run's headings, paragraphs,
//! key-value blocks (seed, plan, timings), tables and figures, that references nothing outside
//! itself.
//!
//! Self-containment, by construction:
//! - figures are inline `<svg>` elements (the SVG namespace attribute, the only URL plotters
//!   writes, is dropped: HTML5 does not need it), or PNGs as `data:image/png;base64,` URIs;
//! - the embedded DejaVu Sans is a `data:font/ttf;base64,` URI in an `@font-face` rule, named
//!   `DejaVu Sans`, the first family of [`super::FONT_FAMILY`] that every SVG `<text>` asks for,
//!   so SVG text is shown in the font plotters measured it with, offline; text stays text
//!   (selectable, searchable) rather than being converted to paths;
//! - no scripts, no links, no external style sheets.
//!
//! All text is escaped with [`escape`] (`& < > " '`). Base64 is RFC 4648 with padding.

use std::path::Path;

use super::draw::FONT_BYTES;
use super::plot::{render_png, render_svg, Figure};
use super::table::Table;
use super::ReportError;

/// Escape text for HTML element content and quoted attribute values: `&`, `<`, `>`, `"`, `'`.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            other => out.push(other),
        }
    }
    out
}

/// RFC 4648 base64 with `=` padding.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let sym = |i: u32| char::from(ALPHABET[(i & 63) as usize]);
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = |i: usize| u32::from(chunk.get(i).copied().unwrap_or(0));
        let n = (b(0) << 16) | (b(1) << 8) | b(2);
        out.push(sym(n >> 18));
        out.push(sym(n >> 12));
        out.push(if chunk.len() > 1 { sym(n >> 6) } else { '=' });
        out.push(if chunk.len() > 2 { sym(n) } else { '=' });
    }
    out
}

/// Prepare a plotters SVG document for inlining in HTML: drop the namespace attribute and let
/// CSS scale it to the page width.
pub fn inline_svg(svg: &str) -> String {
    let s = svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1);
    s.replacen("<svg ", "<svg role=\"img\" preserveAspectRatio=\"xMidYMid meet\" ", 1)
}

#[derive(Debug, Clone)]
enum Block {
    Heading { level: u8, text: String, id: String },
    Paragraph(String),
    Preformatted(String),
    KeyValues { title: String, pairs: Vec<(String, String)> },
    Table(Table),
    Figure { body: String, caption: String, number: usize },
}

/// The report builder. Methods append blocks in order; [`Report::render`] gives the page.
///
/// ```
/// use slipsense::report::{Report, Table, Cell};
/// let mut r = Report::new("slipsense reproduce");
/// r.heading(2, "Run").key_values("Run", vec![("seed".into(), "42".into())]);
/// r.table(Table::new("Table II", vec!["method".into(), "a_z".into()])
///     .row(vec![Cell::text("ANN"), Cell::compare("2.20", "2.17")]));
/// let html = r.render();
/// assert!(html.contains("<h2 id=\"sec-1\">Run</h2>") && !html.contains("http://"));
/// ```
#[derive(Debug, Clone)]
pub struct Report {
    title: String,
    blocks: Vec<Block>,
    embed_font: bool,
    figures: usize,
    sections: usize,
}

impl Report {
    /// An empty report with a page title (also the `<h1>`). The font is embedded by default.
    pub fn new(title: impl Into<String>) -> Self {
        Report { title: title.into(), blocks: Vec::new(), embed_font: true, figures: 0, sections: 0 }
    }

    /// Embed the DejaVu Sans `@font-face` (default `true`, about 1 MB of base64). Without it the
    /// page falls back to the reader's sans-serif font and SVG text may not fit its boxes.
    pub fn embed_font(&mut self, yes: bool) -> &mut Self {
        self.embed_font = yes;
        self
    }

    /// A section heading; `level` is clamped to 2..=4 (`<h1>` is the title). Level-2 headings
    /// are listed in the page's contents.
    pub fn heading(&mut self, level: u8, text: impl Into<String>) -> &mut Self {
        self.sections += 1;
        let id = format!("sec-{}", self.sections);
        self.blocks.push(Block::Heading { level: level.clamp(2, 4), text: text.into(), id });
        self
    }

    /// A paragraph of plain text.
    pub fn paragraph(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Paragraph(text.into()));
        self
    }

    /// Preformatted text (logs, command lines), shown in a monospace block.
    pub fn preformatted(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Preformatted(text.into()));
        self
    }

    /// A titled block of key-value pairs (seed, plan, timings, versions).
    pub fn key_values(&mut self, title: impl Into<String>, pairs: Vec<(String, String)>) -> &mut Self {
        self.blocks.push(Block::KeyValues { title: title.into(), pairs });
        self
    }

    /// A table.
    pub fn table(&mut self, table: Table) -> &mut Self {
        self.blocks.push(Block::Table(table));
        self
    }

    /// A figure rendered now as inline SVG, numbered "Figure n." before its caption.
    pub fn figure(&mut self, fig: &Figure, caption: impl Into<String>) -> Result<&mut Self, ReportError> {
        let body = inline_svg(&render_svg(fig)?);
        Ok(self.push_figure(body, caption.into()))
    }

    /// A figure rendered now as PNG and embedded as a `data:` URI (smaller than SVG for figures
    /// with very many points), numbered like [`Report::figure`].
    pub fn figure_png(&mut self, fig: &Figure, caption: impl Into<String>) -> Result<&mut Self, ReportError> {
        let png = render_png(fig)?;
        let alt = escape(&fig.name());
        let body = format!(
            "<img width=\"{}\" height=\"{}\" alt=\"{alt}\" src=\"data:image/png;base64,{}\">",
            fig.width,
            fig.height,
            base64(&png)
        );
        Ok(self.push_figure(body, caption.into()))
    }

    fn push_figure(&mut self, body: String, caption: String) -> &mut Self {
        self.figures += 1;
        self.blocks.push(Block::Figure { body, caption, number: self.figures });
        self
    }

    /// The complete HTML page.
    pub fn render(&self) -> String {
        let mut h = String::with_capacity(1 << 16);
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        h.push_str(&format!("<title>{}</title>\n<style>\n", escape(&self.title)));
        if self.embed_font {
            h.push_str("@font-face { font-family: \"DejaVu Sans\"; font-style: normal; font-weight: normal; src: url(data:font/ttf;base64,");
            h.push_str(&base64(FONT_BYTES));
            h.push_str(") format(\"truetype\"); }\n");
        }
        h.push_str(CSS);
        h.push_str("</style>\n</head>\n<body>\n<main>\n");
        h.push_str(&format!("<h1>{}</h1>\n", escape(&self.title)));
        let toc: Vec<(&str, &str)> = self
            .blocks
            .iter()
            .filter_map(|b| match b {
                Block::Heading { level: 2, text, id } => Some((id.as_str(), text.as_str())),
                _ => None,
            })
            .collect();
        if toc.len() > 1 {
            h.push_str("<nav><ol>\n");
            for (id, text) in toc {
                h.push_str(&format!("<li><a href=\"#{id}\">{}</a></li>\n", escape(text)));
            }
            h.push_str("</ol></nav>\n");
        }
        for b in &self.blocks {
            match b {
                Block::Heading { level, text, id } => {
                    h.push_str(&format!("<h{level} id=\"{id}\">{}</h{level}>\n", escape(text)));
                }
                Block::Paragraph(t) => h.push_str(&format!("<p>{}</p>\n", escape(t))),
                Block::Preformatted(t) => h.push_str(&format!("<pre>{}</pre>\n", escape(t))),
                Block::KeyValues { title, pairs } => {
                    h.push_str("<dl class=\"kv\">\n");
                    if !title.is_empty() {
                        h.push_str(&format!("<div class=\"kv-title\">{}</div>\n", escape(title)));
                    }
                    for (k, v) in pairs {
                        h.push_str(&format!("<dt>{}</dt><dd>{}</dd>\n", escape(k), escape(v)));
                    }
                    h.push_str("</dl>\n");
                }
                Block::Table(t) => {
                    h.push_str("<div class=\"table\">\n");
                    h.push_str(&t.to_html());
                    h.push_str("</div>\n");
                }
                Block::Figure { body, caption, number } => {
                    h.push_str(&format!("<figure id=\"fig-{number}\">\n"));
                    h.push_str(body);
                    h.push_str(&format!(
                        "\n<figcaption><b>Figure {number}.</b> {}</figcaption>\n</figure>\n",
                        escape(caption)
                    ));
                }
            }
        }
        h.push_str("</main>\n</body>\n</html>\n");
        h
    }

    /// Render and write the page to `path` atomically ([`crate::util::write_atomic`]).
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        crate::util::write_bytes_atomic(path, self.render().as_bytes())
            .map_err(|source| ReportError::Io { path: path.to_path_buf(), source })
    }
}

const CSS: &str = r#"body { margin: 0; background: #fafafa; color: #1a1a1a;
  font-family: "DejaVu Sans", sans-serif; font-size: 16px; line-height: 1.5; }
main { max-width: 1200px; margin: 0 auto; padding: 24px 32px 64px; background: #fff; }
h1 { font-size: 30px; margin: 8px 0 16px; }
h2 { font-size: 24px; margin: 36px 0 12px; border-bottom: 2px solid #ddd; padding-bottom: 4px; }
h3 { font-size: 20px; margin: 24px 0 8px; }
h4 { font-size: 17px; margin: 18px 0 6px; }
nav ol { margin: 0 0 16px; padding-left: 24px; }
nav a { color: #1f5fa0; text-decoration: none; }
pre { background: #f3f3f3; padding: 10px 14px; overflow-x: auto; font-size: 14px; }
dl.kv { display: grid; grid-template-columns: max-content 1fr; gap: 2px 18px;
  background: #f6f8fa; border: 1px solid #e1e4e8; padding: 10px 16px; margin: 12px 0; }
dl.kv .kv-title { grid-column: 1 / span 2; font-weight: bold; margin-bottom: 4px; }
dl.kv dt { color: #555; } dl.kv dd { margin: 0; font-variant-numeric: tabular-nums; }
div.table { overflow-x: auto; margin: 12px 0; }
table { border-collapse: collapse; font-size: 15px; font-variant-numeric: tabular-nums; }
caption { caption-side: top; text-align: left; font-weight: bold; padding: 4px 0 8px; }
th, td { border: 1px solid #d0d7de; padding: 4px 10px; text-align: right; }
th { background: #f0f3f6; text-align: center; }
td:first-child, th:first-child { text-align: left; }
tbody tr:nth-child(even) { background: #fafbfc; }
span.paper { color: #777; font-size: 0.9em; }
span.detail { color: #555; font-size: 0.85em; }
span.limit { color: #b00020; font-weight: bold; }
p.note { color: #555; font-size: 14px; margin-top: 4px; }
figure { margin: 20px 0 28px; }
figure svg, figure img { display: block; max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { margin-top: 6px; font-size: 15px; color: #333; }
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        // RFC 4648 section 10 test vectors.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn escape_covers_the_five_characters() {
        assert_eq!(escape(r#"<a href="x">'&'</a>"#), "&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;");
        assert_eq!(escape("κ ± 35°"), "κ ± 35°");
    }

    #[test]
    fn inline_svg_drops_the_namespace() {
        let s = inline_svg(
            "<svg width=\"1\" height=\"1\" viewBox=\"0 0 1 1\" xmlns=\"http://www.w3.org/2000/svg\">\n</svg>",
        );
        assert!(!s.contains("http"));
        assert!(s.starts_with("<svg role=\"img\""));
    }
}

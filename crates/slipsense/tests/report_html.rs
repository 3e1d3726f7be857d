//! The HTML report: self-contained (no external reference of any kind), escaped, with inline
//! SVG figures, PNG data URIs that decode, and the embedded font.

use slipsense::report::html::{base64, escape};
use slipsense::report::plot::{BarChart, BarSeries, Figure, MarkerShape, Series, XyChart};
use slipsense::report::{Cell, Report, Table};

fn figure(title: &str) -> Figure {
    let x: Vec<f64> = (0..50).map(f64::from).collect();
    let c = XyChart::new("measured κ (%)", "estimated κ (%) <&>")
        .series(Series::markers(
            "ANN",
            x.clone(),
            x.iter().map(|v| v * 1.02).collect(),
            MarkerShape::Circle,
        ))
        .identity_line();
    Figure::single(title, c)
}

fn report() -> Report {
    let mut r = Report::new("slipsense <reproduce> & \"check\"");
    r.heading(2, "Run & plan").key_values(
        "Run <1>",
        vec![
            ("seed".into(), "42".into()),
            ("plan <file>".into(), "a&b.toml".into()),
            ("timings".into(), "3.2 s".into()),
        ],
    );
    r.paragraph("Text with <script>alert('x')</script> & an ampersand.");
    r.preformatted("slipsense reproduce --seed 42 > out.txt");
    r.table(
        Table::new("Table II <NRMS>", vec!["method".into(), "a_z".into()])
            .row(vec![Cell::text("ANN"), Cell::compare("2.20", "2.17")])
            .row(vec![Cell::text("<b>RF</b>"), Cell::number(f64::NAN, 2)])
            .with_note("paper values in parentheses"),
    );
    r.heading(2, "Figures");
    r.figure(
        &figure("Fig. 20 <ANN>"),
        "Estimated vs measured, \"Data Set 1\" & more",
    )
    .unwrap();
    let bars = BarChart {
        groups: vec!["DS 1".into()],
        series: vec![BarSeries::new("GBM", vec![5.62]).with_reference(vec![5.62])],
        ..Default::default()
    };
    r.figure(&Figure::single("Fig. 19", bars), "bars").unwrap();
    r.figure_png(&figure("Fig. 20 PNG"), "the same as PNG")
        .unwrap();
    r
}

/// Every occurrence of `needle` is followed by one of `allowed`.
fn all_followed_by(hay: &str, needle: &str, allowed: &[&str]) -> bool {
    hay.match_indices(needle).all(|(i, _)| {
        let rest = &hay[i + needle.len()..];
        allowed.iter().any(|a| rest.starts_with(a))
    })
}

#[test]
fn the_page_references_nothing_outside_itself() {
    let html = report().render();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "a URL leaked into the page"
    );
    assert!(!html.contains("file:") && !html.contains("//cdn"));
    assert!(
        all_followed_by(&html, "src=\"", &["data:image/png;base64,"]),
        "an src that is not a data URI"
    );
    assert!(all_followed_by(&html, "src=", &["\"data:"]));
    assert!(
        all_followed_by(&html, "url(", &["data:font/ttf;base64,"]),
        "a url() that is not a data URI"
    );
    assert!(
        all_followed_by(&html, "href=\"", &["#"]),
        "a link that leaves the page"
    );
    assert!(!html.contains("<link") && !html.contains("<script") && !html.contains("@import"));
    assert!(!html.to_lowercase().contains("xlink:href"));
}

#[test]
fn the_font_is_embedded_as_a_data_uri_and_can_be_left_out() {
    let html = report().render();
    let start = html.find("url(data:font/ttf;base64,").unwrap() + "url(data:font/ttf;base64,".len();
    let end = start + html[start..].find(')').unwrap();
    let b64 = &html[start..end];
    // TrueType files begin with the sfnt version 0x00010000, base64 "AAEAAA".
    assert!(b64.starts_with("AAEAAA"));
    let font = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/fonts/DejaVuSans.ttf"
    ))
    .unwrap();
    assert_eq!(decode_base64(b64), font);
    assert!(html.contains("font-family: \"DejaVu Sans\""));
    let mut r = report();
    r.embed_font(false);
    let lean = r.render();
    assert!(!lean.contains("@font-face") && lean.len() + 900_000 < html.len());
}

#[test]
fn text_is_escaped_everywhere() {
    let html = report().render();
    assert!(html.contains("<title>slipsense &lt;reproduce&gt; &amp; &quot;check&quot;</title>"));
    assert!(html.contains("<h1>slipsense &lt;reproduce&gt; &amp; &quot;check&quot;</h1>"));
    assert!(html.contains("<h2 id=\"sec-1\">Run &amp; plan</h2>"));
    assert!(html.contains(
        "<p>Text with &lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; an ampersand.</p>"
    ));
    assert!(html.contains("<dt>plan &lt;file&gt;</dt><dd>a&amp;b.toml</dd>"));
    assert!(html.contains("<div class=\"kv-title\">Run &lt;1&gt;</div>"));
    assert!(html.contains("<pre>slipsense reproduce --seed 42 &gt; out.txt</pre>"));
    assert!(html.contains("<caption>Table II &lt;NRMS&gt;</caption>"));
    assert!(html.contains("<td>&lt;b&gt;RF&lt;/b&gt;</td><td>–</td>"));
    assert!(html.contains("<span class=\"ours\">2.20</span> <span class=\"paper\""));
    assert!(html.contains(
        "<b>Figure 1.</b> Estimated vs measured, &quot;Data Set 1&quot; &amp; more</figcaption>"
    ));
    // SVG text inside the page is escaped too (by plotters' SVG backend).
    assert!(
        html.contains("\nFig. 20 &lt;ANN&gt;\n")
            && html.contains("\nestimated κ (%) &lt;&amp;&gt;\n")
    );
    assert!(!html.contains("<script>") && !html.contains("<b>RF"));
    assert_eq!(escape("<&>\"'"), "&lt;&amp;&gt;&quot;&#39;");
}

#[test]
fn figures_are_inline_svg_and_png_data_uris_that_decode() {
    let html = report().render();
    assert_eq!(html.matches("<svg ").count(), 2);
    assert_eq!(html.matches("</svg>").count(), 2);
    assert!(html.contains("<figure id=\"fig-3\">"));
    assert!(html.contains("\n<nav><ol>\n<li><a href=\"#sec-1\">Run &amp; plan</a></li>\n<li><a href=\"#sec-2\">Figures</a></li>\n</ol></nav>\n"));
    let tag = "src=\"data:image/png;base64,";
    let start = html.find(tag).unwrap() + tag.len();
    let end = start + html[start..].find('"').unwrap();
    let png_bytes = decode_base64(&html[start..end]);
    let mut reader = png::Decoder::new(png_bytes.as_slice()).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (900, 600));
    let inked = buf[..info.buffer_size()]
        .chunks_exact(3)
        .filter(|p| p != &[255, 255, 255])
        .count();
    assert!(inked > 900 * 600 / 100, "blank PNG: {inked}");
}

#[test]
fn write_is_atomic_and_matches_render() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("index.html");
    let r = report();
    r.write(&path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), r.render());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "a temporary file was left behind"
    );
    let err = r.write(&dir.path().join("missing/index.html")).unwrap_err();
    assert!(err.to_string().contains("missing/index.html"), "{err}");
}

#[test]
fn base64_round_trips_arbitrary_bytes() {
    let bytes: Vec<u8> = (0..=255u8).cycle().take(1000).collect();
    for n in [0, 1, 2, 3, 4, 5, 999, 1000] {
        assert_eq!(decode_base64(&base64(&bytes[..n])), &bytes[..n]);
    }
}

/// A plain RFC 4648 decoder, written independently of the library's encoder.
fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes = s.as_bytes();
    assert_eq!(bytes.len() % 4, 0);
    let mut out = Vec::new();
    for q in bytes.chunks(4) {
        let pad = q.iter().filter(|&&c| c == b'=').count();
        let n = q
            .iter()
            .take(4 - pad)
            .fold(0u32, |acc, &c| (acc << 6) | u32::from(val(c)))
            << (6 * pad);
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

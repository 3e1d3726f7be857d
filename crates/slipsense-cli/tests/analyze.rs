//! `slipsense analyze` as a user runs it: every figure file from a campaign directory, PNGs that
//! are not blank (pixels read with the `png` crate), and the samples-file form.

use std::path::Path;
use std::process::{Command, Output};

const STEMS: [&str; 10] = [
    "fig06_accelerations",
    "fig07_ax",
    "fig08_ay",
    "fig09_az",
    "fig10_az_features",
    "fig11_z_min",
    "fig12_z_diff",
    "fig13_fx",
    "fig15_deformation",
    "fig17_vz_patch",
];

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slipsense")).args(args).output().expect("run slipsense")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "status {:?}; stderr: {}", o.status, String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Decode a PNG and return (width, height, fraction of pixels that are not the background
/// white, number of distinct colours).
fn png_stats(path: &Path) -> (u32, u32, f64, usize) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    let px: Vec<&[u8]> = buf.chunks(3).collect();
    let ink = px.iter().filter(|p| p[0] < 250 || p[1] < 250 || p[2] < 250).count();
    let mut colours: Vec<[u8; 3]> = px.iter().map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort_unstable();
    colours.dedup();
    (info.width, info.height, ink as f64 / px.len() as f64, colours.len())
}

#[test]
fn analyze_a_campaign_writes_every_figure_and_the_samples_form_skips_what_it_cannot_draw() {
    let tmp = tempfile::tempdir().unwrap();
    let camp = tmp.path().join("campaign");
    let figs = tmp.path().join("figs");
    ok(&run(&["simulate", "--plan", "paper", "--out", camp.to_str().unwrap()]));
    let line = ok(&run(&["analyze", camp.to_str().unwrap(), "--out", figs.to_str().unwrap()]));
    assert!(line.contains("10 figures") && line.contains("none skipped"), "{line}");
    for stem in STEMS {
        let svg = std::fs::read_to_string(figs.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{stem}.svg has no text");
        let (w, h, ink, colours) = png_stats(&figs.join(format!("{stem}.png")));
        // Not blank: axes, text and data cover at least 2 % of the pixels in several colours.
        assert!(w >= 900 && h >= 500, "{stem}: {w}x{h}");
        assert!(ink > 0.02 && colours > 20, "{stem}: ink {ink}, {colours} colours");
    }
    let html = std::fs::read_to_string(figs.join("index.html")).unwrap();
    assert!(!html.contains("http:") && !html.contains("https:") && !html.contains("file:"), "external reference");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(figs.join("analysis.json")).unwrap()).unwrap();
    assert_eq!(json["figures"].as_array().unwrap().len(), 10);
    assert!(json["checks"]["fig15_deformation"]["driving"]["peak_deg"].as_f64().unwrap() > 0.0);
    assert!(json["checks"]["fig15_deformation"]["braking"]["peak_deg"].as_f64().unwrap() < 0.0);

    // A samples file, without and with the feature columns.
    for with_features in [false, true] {
        let samples = tmp.path().join(format!("samples_{with_features}.csv"));
        let mut args = vec!["preprocess", camp.to_str().unwrap(), "--out", samples.to_str().unwrap()];
        if with_features {
            args.push("--features");
        }
        ok(&run(&args));
        let out = tmp.path().join(format!("from_samples_{with_features}"));
        let line = ok(&run(&["analyze", samples.to_str().unwrap(), "--out", out.to_str().unwrap()]));
        assert!(line.contains("6 figures"), "{line}");
        for stem in ["fig06_accelerations", "fig10_az_features", "fig15_deformation", "fig17_vz_patch"] {
            assert!(line.contains(&format!("{stem} (needs the recordings")), "{line}");
            assert!(!out.join(format!("{stem}.png")).exists());
        }
        for stem in ["fig07_ax", "fig08_ay", "fig09_az", "fig11_z_min", "fig12_z_diff", "fig13_fx"] {
            let (_, _, ink, _) = png_stats(&out.join(format!("{stem}.png")));
            assert!(ink > 0.02, "{stem}");
        }
        let html = std::fs::read_to_string(out.join("index.html")).unwrap();
        let said = html.contains("Features from the 20-point window");
        assert_eq!(said, !with_features, "the caption says where the features come from");
    }
}

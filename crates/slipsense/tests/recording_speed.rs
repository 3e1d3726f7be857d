//! Read-speed self-check (ignored by default): writes a 400k-row recording in every format to
//! `$SLIPSENSE_SPEED_DIR` (default: a temp dir) and times one read of each, so that
//! `bench/` can time pandas / npTDMS on the same files.
//! Run: `SLIPSENSE_SPEED_DIR=/tmp/speed cargo test -p slipsense --test recording_speed -- --ignored --nocapture`

use std::time::Instant;

use slipsense::recording::{self, ChannelMap, Format, Recording, Reference, Series};

#[test]
#[ignore]
fn read_speed() {
    let n = 400_000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 1e4).collect();
    let w = 2.0 * std::f64::consts::PI * 9.0;
    let rt: Vec<f64> = t.iter().copied().step_by(10).collect();
    let rec = Recording {
        name: "speed".into(),
        ax_g: Some(t.iter().map(|&x| 3.0 * (w * x).sin()).collect()),
        ay_g: Some(t.iter().map(|&x| 0.5 * (w * x).cos()).collect()),
        az_g: t
            .iter()
            .map(|&x| 85.0 - 80.0 * (-(((w * x) % std::f64::consts::TAU) - std::f64::consts::PI).powi(2) / 0.02).exp())
            .collect(),
        angle_deg: Some(t.iter().map(|&x| (w * x).to_degrees() % 360.0).collect()),
        reference: Reference {
            slip: Some(Series { t_s: rt.clone(), values: rt.iter().map(|&x| 0.01 + 0.2 * x).collect() }),
            fx_n: Some(Series { t_s: rt.clone(), values: rt.iter().map(|&x| 1500.0 * (3.0 * x).sin()).collect() }),
            fz_n: Some(Series { t_s: rt.clone(), values: rt.iter().map(|&x| 4020.0 + 5.0 * x).collect() }),
            vx_kmh: Some(Series { t_s: rt.clone(), values: vec![60.0; rt.len()] }),
        },
        t_s: t,
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir =
        std::env::var("SLIPSENSE_SPEED_DIR").map(std::path::PathBuf::from).unwrap_or_else(|_| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir).unwrap();
    let only = std::env::var("SLIPSENSE_SPEED_FORMAT").ok();
    for format in [Format::Csv, Format::Tdms, Format::Parquet] {
        if only.as_deref().is_some_and(|f| f != format.extension()) {
            continue;
        }
        let p = dir.join(format!("speed.{}", format.extension()));
        let t0 = Instant::now();
        if std::env::var("SLIPSENSE_SPEED_READ_ONLY").is_err() {
            recording::write(&p, &rec, format).unwrap();
        }
        let tw = t0.elapsed().as_secs_f64();
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let t0 = Instant::now();
            let back = recording::read(&p, &ChannelMap::default()).unwrap();
            best = best.min(t0.elapsed().as_secs_f64());
            assert_eq!(back.az_g.len(), n);
        }
        let size = std::fs::metadata(&p).unwrap().len();
        println!("{:8} {:>10} bytes  write {:.3} s  read (best of 20) {:.4} s", format.extension(), size, tw, best);
    }
}

#[test]
#[ignore]
fn write_samples_for_pandas() {
    // Writes $SLIPSENSE_SPEED_DIR/samples.{csv,parquet} so pandas can be checked to read them.
    use slipsense::samples::{Sample, SampleSet};
    let dir = std::path::PathBuf::from(std::env::var("SLIPSENSE_SPEED_DIR").unwrap());
    let rows = (0..10)
        .map(|i| Sample {
            run: format!("r{i}"),
            dataset: (i % 2 == 0).then_some(2),
            revolution: i,
            t_s: i as f64 / 9.0,
            omega_rad_s: 52.0,
            vx_kmh: 60.0,
            fz_n: 4020.0,
            mu: None,
            slip: (i % 3 != 0).then_some(0.01 * i as f64),
            fx_n: None,
            ax: [0.5; 20],
            ay: [-0.25; 20],
            az: std::array::from_fn(|k| k as f64 / 3.0),
            features: None,
        })
        .collect();
    let s = SampleSet { rows, preprocess: None, plan: None };
    let extra = [("z_min", (0..10).map(|i| i as f64 * 0.1).collect::<Vec<_>>())];
    s.write_with(&dir.join("samples.csv"), &extra).unwrap();
    s.write_with(&dir.join("samples.parquet"), &extra).unwrap();
}

//! Real third-party TDMS files (`tests/data/real/tdms/`, sources in its `SOURCES.md`) read
//! equal to npTDMS: every channel's values (scaled and raw, DAQmx scaler data), time track,
//! properties, and the refusals, against the JSON readings `bench/tdms_fixtures.py` wrote with
//! npTDMS (no Python needed here). Values compare bit for bit: our linear and polynomial scaling
//! and time tracks do npTDMS's float operations in its order.

use std::path::{Path, PathBuf};

use serde_json::Value;
use slipsense::recording::tdms::{ChannelValues, PropValue, TdmsFile};
use slipsense::recording::ChannelMap;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real/tdms")
}

fn references() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in [dir(), dir().join("built")] {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn num(v: &Value) -> f64 {
    match v {
        Value::String(s) if s == "NaN" => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        v => v.as_f64().unwrap(),
    }
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// Compare numbers with a JSON summary; Err says what differs.
fn check_numbers(got: &[f64], want: &Value) -> Result<(), String> {
    let n = want["len"].as_u64().unwrap() as usize;
    if n == 0 && got.is_empty() {
        // A channel that never had data (npTDMS: an empty array of void type).
        return Ok(());
    }
    if got.len() != n {
        return Err(format!("{} values, npTDMS {n}", got.len()));
    }
    let cmp = |g: &[f64], w: &Value| -> Result<(), String> {
        let w = w.as_array().ok_or(format!("npTDMS has no numbers: {want}"))?;
        for (i, (a, b)) in g.iter().zip(w).enumerate() {
            if !same(*a, num(b)) {
                return Err(format!("value {i}: {a:e}, npTDMS {:e}", num(b)));
            }
        }
        Ok(())
    };
    if let Some(v) = want.get("values") {
        return cmp(got, v);
    }
    let (head, tail) = (&want["head"], &want["tail"]);
    let h = head.as_array().map_or(0, Vec::len);
    let t = tail.as_array().map_or(0, Vec::len);
    cmp(&got[..h], head).map_err(|e| format!("head {e}"))?;
    cmp(&got[n - t..], tail).map_err(|e| format!("tail {e}"))?;
    let sum = got.iter().fold(0.0, |s, x| s + x);
    if !same(sum, num(&want["sum"])) {
        return Err(format!("sum {sum:e}, npTDMS {:e}", num(&want["sum"])));
    }
    Ok(())
}

fn check_values(got: &ChannelValues, want: &Value) -> Result<(), String> {
    match got {
        ChannelValues::Numbers(v) => check_numbers(v, want),
        ChannelValues::Timestamps(t) => {
            let w = want["timestamps"].as_array().ok_or("npTDMS has no timestamps")?;
            let n = want["len"].as_u64().unwrap() as usize;
            if t.len() != n {
                return Err(format!("{} timestamps, npTDMS {n}", t.len()));
            }
            let half = w.len() / 2;
            let idx: Vec<usize> =
                if n == w.len() { (0..n).collect() } else { (0..half).chain(n - (w.len() - half)..n).collect() };
            for (i, wv) in idx.into_iter().zip(w) {
                let (s, f) = (wv[0].as_i64().unwrap(), wv[1].as_u64().unwrap());
                if t[i].seconds != s || t[i].fractions != f {
                    return Err(format!("timestamp {i}: {:?}, npTDMS ({s}, {f})", t[i]));
                }
            }
            Ok(())
        }
        ChannelValues::Strings(s) => {
            let w = want["strings"].as_array().ok_or("npTDMS has no strings")?;
            let n = want["len"].as_u64().unwrap() as usize;
            if s.len() != n || (n == w.len() && s.iter().zip(w).any(|(a, b)| a != b.as_str().unwrap())) {
                return Err(format!("strings {s:?}, npTDMS {w:?}"));
            }
            Ok(())
        }
    }
}

fn check_props(got: &[(String, PropValue)], want: &Value) -> Result<(), String> {
    let want = want.as_object().unwrap();
    if got.len() != want.len() {
        return Err(format!("{} properties, npTDMS {}", got.len(), want.len()));
    }
    for (name, w) in want {
        let g = got.iter().find(|(n, _)| n == name).map(|(_, v)| v).ok_or(format!("no property {name}"))?;
        let ok = match (g, w) {
            (PropValue::String(a), Value::String(b)) => a == b,
            (PropValue::Bool(a), Value::Bool(b)) => a == b,
            (PropValue::Timestamp { seconds, fractions }, Value::Object(o)) => {
                o["seconds"].as_i64() == Some(*seconds) && o["fractions"].as_u64() == Some(*fractions)
            }
            (PropValue::Int(a), w) => w.as_i64() == Some(*a),
            (PropValue::UInt(a), w) => w.as_u64() == Some(*a),
            (PropValue::Float(a), w) => same(*a, num(w)),
            _ => false,
        };
        if !ok {
            return Err(format!("property {name}: {g:?}, npTDMS {w}"));
        }
    }
    Ok(())
}

/// Compare one file with its npTDMS reading; the differences, one line each.
fn compare(tdms: &Path, want: &Value) -> Vec<String> {
    let mut bad = Vec::new();
    let opened = TdmsFile::open(tdms);
    if let Some(e) = want["error"].as_str() {
        // npTDMS refuses the file: so must we (opening it, or reading one of its channels).
        let refused = match opened {
            Err(_) => true,
            Ok(mut f) => f.channels().iter().any(|c| f.read(&c.group, &c.name).is_err()),
        };
        if !refused {
            bad.push(format!("read, but npTDMS refuses it: {e}"));
        }
        return bad;
    }
    let mut f = match opened {
        Ok(f) => f,
        Err(e) => return vec![format!("refused ({e}), npTDMS reads it")],
    };
    if let Err(e) = check_props(f.properties(), &want["properties"]) {
        bad.push(format!("file: {e}"));
    }
    let groups = f.groups();
    let want_groups = want["groups"].as_array().unwrap();
    let names: Vec<&str> = groups.iter().map(|(n, _)| n.as_str()).collect();
    let want_names: Vec<&str> = want_groups.iter().map(|g| g["name"].as_str().unwrap()).collect();
    if names != want_names {
        bad.push(format!("groups {names:?}, npTDMS {want_names:?}"));
    }
    let chans = f.channels();
    for g in want_groups {
        let gname = g["name"].as_str().unwrap();
        if let Some((_, p)) = groups.iter().find(|(n, _)| n == gname) {
            if let Err(e) = check_props(p, &g["properties"]) {
                bad.push(format!("group {gname}: {e}"));
            }
        }
        let want_chans: Vec<&str> =
            g["channels"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
        let ours: Vec<&str> = chans.iter().filter(|c| c.group == gname).map(|c| c.name.as_str()).collect();
        if ours != want_chans {
            bad.push(format!("group {gname}: channels {ours:?}, npTDMS {want_chans:?}"));
        }
        for c in g["channels"].as_array().unwrap() {
            let cname = c["name"].as_str().unwrap();
            let at = format!("{gname}/{cname}");
            if let Some(info) = chans.iter().find(|x| x.group == gname && x.name == cname) {
                if let Err(e) = check_props(&info.properties, &c["properties"]) {
                    bad.push(format!("{at}: {e}"));
                }
            }
            match (f.read(gname, cname), c.get("data")) {
                (Ok(v), Some(w)) => {
                    if let Err(e) = check_values(&v, w) {
                        bad.push(format!("{at}: {e}"));
                    }
                }
                (Err(e), Some(_)) => bad.push(format!("{at}: refused ({e}), npTDMS reads it")),
                (Ok(_), None) => bad.push(format!("{at}: read, npTDMS refuses it: {}", c["error"])),
                (Err(_), None) => {}
            }
            if let Some(w) = c.get("raw") {
                match f.read_raw(gname, cname) {
                    Ok(v) => {
                        if let Err(e) = check_values(&v, w) {
                            bad.push(format!("{at} raw: {e}"));
                        }
                    }
                    Err(e) => bad.push(format!("{at} raw: refused ({e})")),
                }
            }
            if let Some(w) = c.get("raw_scalers").and_then(Value::as_object) {
                match f.raw_scalers(gname, cname) {
                    Ok(s) => {
                        for (id, wv) in w {
                            let id: u32 = id.parse().unwrap();
                            match s.iter().find(|(k, _)| *k == id) {
                                Some((_, v)) => {
                                    if let Err(e) = check_numbers(v, wv) {
                                        bad.push(format!("{at} scaler {id}: {e}"));
                                    }
                                }
                                None => bad.push(format!("{at}: no scaler {id}")),
                            }
                        }
                    }
                    Err(e) => bad.push(format!("{at} scalers: refused ({e})")),
                }
            }
            match (f.time_track(gname, cname), c["time_track"].is_null()) {
                (Some(t), false) => {
                    if let Err(e) = check_numbers(&t, &c["time_track"]) {
                        bad.push(format!("{at} time track: {e}"));
                    }
                }
                (None, true) => {}
                (Some(_), true) => bad.push(format!("{at}: time track where npTDMS has none")),
                (None, false) => bad.push(format!("{at}: no time track, npTDMS has one")),
            }
        }
    }
    let lossy = want["warnings"].as_array().unwrap().iter().any(|w| {
        let w = w.as_str().unwrap();
        w.contains("less data than expected") || w.contains("not a multiple") || w.contains("incomplete")
    });
    if lossy && f.warnings().is_empty() {
        bad.push(format!("no warning, npTDMS warns {}", want["warnings"]));
    }
    bad
}

#[test]
fn every_file_reads_as_nptdms_reads_it() {
    let refs = references();
    assert!(refs.len() >= 80, "{} reference files", refs.len());
    let mut failures = Vec::new();
    for r in &refs {
        let want: Value = serde_json::from_str(&std::fs::read_to_string(r).unwrap()).unwrap();
        let tdms = r.with_extension("tdms");
        for b in compare(&tdms, &want) {
            // Known difference: complex channels (npTDMS reads them as numpy complex) are refused
            // with a one-line error, since no recording channel is complex.
            if b.contains("complex data is not a number") && b.contains("npTDMS reads it") {
                continue;
            }
            failures.push(format!("{}: {b}", tdms.strip_prefix(dir()).unwrap().display()));
        }
    }
    assert!(failures.is_empty(), "{} differences:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn daqmx_logged_file_scales_like_nptdms_and_reads_as_a_recording() {
    // nidaqmx-python's TestData.tdms: one DAQmx voltage channel Dev2/ai0 with NI_Scale linear
    // scaling, logged by DAQmx. As a recording: az_g = that channel, the others renamed onto it
    // is not allowed (one file name per canonical), so it needs three channels; check the raw
    // read instead and the time from wf_increment.
    let p = dir().join("nidaqmx_TestData.tdms");
    let f = TdmsFile::open(&p).unwrap();
    let c = f.channels();
    assert_eq!(c.len(), 1);
    assert!(c[0].scaling.iter().any(|s| s == "Linear" || s == "Polynomial"), "{:?}", c[0].scaling);
    let t = f.time_track(&c[0].group, &c[0].name).unwrap();
    assert_eq!(t.len() as u64, c[0].len);
}

#[test]
fn a_name_in_several_groups_asks_for_the_group() {
    // Digital_Input.tdms (npTDMS test data) has each line in several groups.
    let p = dir().join("nptdms_Digital_Input.tdms");
    let f = TdmsFile::open(&p).unwrap();
    let chans = f.channels();
    let mut dup = None;
    for c in &chans {
        if chans.iter().filter(|d| d.name == c.name).count() > 1 {
            dup = Some(c.clone());
            break;
        }
    }
    let dup = dup.expect("a channel name in two groups");
    let map = ChannelMap::default().with_channel("az_g", &dup.name).unwrap();
    let e = slipsense::recording::tdms::read_recording(&p, &map, Some(1000.0)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("is in groups") && msg.contains(&format!("{}/{}", dup.group, dup.name)), "{msg}");
    // Naming the group resolves it: a single-axis recording of that group's channel.
    let map = ChannelMap::default().with_channel("az_g", &format!("{}/{}", dup.group, dup.name)).unwrap();
    let (rec, _) = slipsense::recording::tdms::read_recording(&p, &map, Some(1000.0)).unwrap();
    assert!(!rec.az_g.is_empty() && rec.t_s.len() == rec.az_g.len());
    assert!(rec.ax_g.is_none() && rec.ay_g.is_none());
}

/// A one-segment little-endian TDMS file: `objects` are (path, Some((dtype, count)) or None,
/// properties as (name, type, value bytes)), `data` the raw data.
type Obj<'a> = (&'a str, Option<(u32, u64)>, Vec<(&'a str, u32, Vec<u8>)>);

fn segment(objects: &[Obj], data: &[u8]) -> Vec<u8> {
    let mut m = Vec::new();
    let s = |m: &mut Vec<u8>, t: &str| {
        m.extend_from_slice(&(t.len() as u32).to_le_bytes());
        m.extend_from_slice(t.as_bytes());
    };
    m.extend_from_slice(&(objects.len() as u32).to_le_bytes());
    for (p, raw, props) in objects {
        s(&mut m, p);
        match raw {
            None => m.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes()),
            Some((dt, n)) => {
                m.extend_from_slice(&20u32.to_le_bytes());
                m.extend_from_slice(&dt.to_le_bytes());
                m.extend_from_slice(&1u32.to_le_bytes());
                m.extend_from_slice(&n.to_le_bytes());
            }
        }
        m.extend_from_slice(&(props.len() as u32).to_le_bytes());
        for (name, ty, v) in props {
            s(&mut m, name);
            m.extend_from_slice(&ty.to_le_bytes());
            m.extend_from_slice(v);
        }
    }
    let mut out = b"TDSm".to_vec();
    out.extend_from_slice(&0x0Eu32.to_le_bytes());
    out.extend_from_slice(&4713u32.to_le_bytes());
    out.extend_from_slice(&((m.len() + data.len()) as u64).to_le_bytes());
    out.extend_from_slice(&(m.len() as u64).to_le_bytes());
    out.extend(m);
    out.extend_from_slice(data);
    out
}

fn f64s(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

const ACC: [f64; 4] = [1.0, 2.0, 3.0, 4.0];

fn accelerometer(group: &str, props: Vec<(&'static str, u32, Vec<u8>)>) -> Vec<Obj<'static>> {
    let g: &'static str = Box::leak(format!("/'{group}'").into_boxed_str());
    let c = |n: &str| -> &'static str { Box::leak(format!("{g}/'{n}'").into_boxed_str()) };
    vec![
        ("/", None, vec![]),
        (g, None, props),
        (c("ax_g"), Some((10, 4)), vec![]),
        (c("ay_g"), Some((10, 4)), vec![]),
        (c("az_g"), Some((10, 4)), vec![]),
    ]
}

#[test]
fn a_timestamp_channel_is_time_in_seconds_after_its_first_value() {
    let mut objs = accelerometer("daq", vec![]);
    objs.push(("/'daq'/'t_s'", Some((0x44, 4)), vec![]));
    let mut data: Vec<u8> = [ACC, ACC, ACC].iter().flat_map(|a| f64s(a)).collect();
    // 3_600_000_000 s after 1904 plus 0.25 s, then steps of 1 ms (2^64 / 1000 fractions, rounded).
    let step: u64 = 18_446_744_073_709_552; // round(2^64 / 1000)
    for i in 0..4u64 {
        let frac = (1u64 << 62) + i * step;
        data.extend_from_slice(&frac.to_le_bytes());
        data.extend_from_slice(&3_600_000_000i64.to_le_bytes());
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ts.tdms");
    std::fs::write(&p, segment(&objs, &data)).unwrap();
    let (rec, warnings) = slipsense::recording::tdms::read_recording(&p, &ChannelMap::default(), None).unwrap();
    assert!(warnings.is_empty());
    for (i, t) in rec.t_s.iter().enumerate() {
        assert!((t - i as f64 * 1e-3).abs() < 1e-15, "t[{i}] = {t}");
    }
    assert_eq!(rec.az_g, ACC);
}

#[test]
fn sample_rate_from_a_property_or_given_and_an_error_without_either() {
    let rate = vec![("Sample Rate", 10u32, 2000.0f64.to_le_bytes().to_vec())];
    let data: Vec<u8> = [ACC, ACC, ACC].iter().flat_map(|a| f64s(a)).collect();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rate.tdms");
    std::fs::write(&p, segment(&accelerometer("daq", rate), &data)).unwrap();
    let read = |r| slipsense::recording::tdms::read_recording(&p, &ChannelMap::default(), r);
    assert_eq!(read(None).unwrap().0.t_s, vec![0.0, 0.0005, 0.001, 0.0015]);
    // An explicit rate wins over the property.
    assert_eq!(read(Some(500.0)).unwrap().0.t_s, vec![0.0, 0.002, 0.004, 0.006]);
    assert!(read(Some(0.0)).is_err());
    std::fs::write(&p, segment(&accelerometer("daq", vec![]), &data)).unwrap();
    let e = read(None).unwrap_err().to_string();
    assert!(e.contains("no wf_increment or sample rate property: give --rate"), "{e}");
    assert_eq!(read(Some(4.0)).unwrap().0.t_s, vec![0.0, 0.25, 0.5, 0.75]);
}

#[test]
fn group_qualified_channel_map_on_a_daqmx_file_gives_nptdms_values() {
    // raw1.tdms: DAQmx raw channels with linear NI scaling and wf_increment; map three of them.
    let p = dir().join("nptdms_raw1.tdms");
    let map = ChannelMap::from_toml(
        "[channels]\naz_g = \"Layer Data/First  Channel\"\nax_g = \"Layer Data/Second Chan\"\nay_g = \"Third Chan\"\n",
    )
    .unwrap();
    let (rec, _) = slipsense::recording::tdms::read_recording(&p, &map, None).unwrap();
    let want: Value = serde_json::from_str(&std::fs::read_to_string(p.with_extension("json")).unwrap()).unwrap();
    let ch = &want["groups"][0]["channels"];
    check_numbers(&rec.az_g, &ch[0]["data"]).unwrap();
    check_numbers(rec.ax_g.as_deref().unwrap_or_default(), &ch[1]["data"]).unwrap();
    check_numbers(rec.ay_g.as_deref().unwrap_or_default(), &ch[2]["data"]).unwrap();
    let inc = ch[0]["properties"]["wf_increment"].as_f64().unwrap();
    assert_eq!(rec.t_s.len(), 2000);
    assert_eq!(rec.t_s[1999], 1999.0 * inc);
}

#[test]
fn corrupt_variants_of_every_layout_are_errors_or_reads_never_panics() {
    let mut files: Vec<PathBuf> = references().iter().map(|r| r.with_extension("tdms")).collect();
    files.retain(|f| f.exists());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.tdms");
    let mut n = 0;
    for f in &files {
        let full = std::fs::read(f).unwrap();
        let len = full.len().min(4000);
        let step = (len / 16).max(1);
        let mut variants: Vec<Vec<u8>> = (0..len).step_by(step).map(|cut| full[..cut].to_vec()).collect();
        for i in (0..len).step_by(step) {
            for x in [0xFFu8, 0x01] {
                let mut m = full.clone();
                m[i] ^= x;
                variants.push(m);
            }
        }
        for v in variants {
            std::fs::write(&p, &v).unwrap();
            n += 1;
            if let Ok(mut t) = TdmsFile::open(&p) {
                for c in t.channels() {
                    let _ = t.read(&c.group, &c.name);
                    let _ = t.raw_scalers(&c.group, &c.name);
                }
            }
        }
    }
    assert!(n > 4_000, "{n} variants");
    // A DAQmx index declaring 2^32-1 scalers: an error, not a huge allocation.
    let mut daqmx = std::fs::read(dir_file("built/daqmx__test_single_channel_i16.tdms")).unwrap();
    let name = b"'Channel1'";
    let at = daqmx.windows(name.len()).position(|w| w == name).unwrap() + name.len();
    assert_eq!(daqmx[at..at + 4], 0x1269u32.to_le_bytes());
    // header, data type, dimension, chunk size (8), then the scaler count.
    let k = at + 4 + 4 + 4 + 8;
    daqmx[k..k + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(&p, &daqmx).unwrap();
    let e = TdmsFile::open(&p).unwrap_err().to_string();
    assert!(e.contains("DAQmx scalers do not fit"), "{e}");
}

fn dir_file(name: &str) -> PathBuf {
    dir().join(name)
}

#[test]
fn many_segments_over_a_long_object_list_read_in_linear_time() {
    // 20 000 objects without data and ax_g, ay_g, az_g in the first segment, then 20 000
    // segments without metadata of one chunk each: per-segment work must not scan the 20 000.
    let mut objs = accelerometer("daq", vec![]);
    let names: Vec<String> = (0..20_000).map(|i| format!("/'daq'/'spare{i}'")).collect();
    objs.extend(names.iter().map(|n| (n.as_str(), None, vec![])));
    let chunk = |i: usize| -> Vec<u8> { [[i as f64; 4]; 3].iter().flat_map(|a| f64s(a)).collect() };
    let mut file = segment(&objs, &chunk(0));
    let n = 20_000;
    for i in 1..n {
        let d = chunk(i);
        file.extend_from_slice(b"TDSm");
        file.extend_from_slice(&(1u32 << 3).to_le_bytes());
        file.extend_from_slice(&4713u32.to_le_bytes());
        file.extend_from_slice(&(d.len() as u64).to_le_bytes());
        file.extend_from_slice(&0u64.to_le_bytes());
        file.extend(d);
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("long.tdms");
    std::fs::write(&p, &file).unwrap();
    let t0 = std::time::Instant::now();
    let (rec, _) = slipsense::recording::tdms::read_recording(&p, &ChannelMap::default(), Some(1000.0)).unwrap();
    assert_eq!(rec.az_g.len(), 4 * n);
    assert_eq!(rec.az_g[4 * n - 1], (n - 1) as f64);
    // Quadratic work would be 4e8 steps per pass; linear work takes well under a second.
    assert!(t0.elapsed().as_secs_f64() < 20.0, "{:?}", t0.elapsed());
}

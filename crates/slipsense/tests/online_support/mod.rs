//! Shared by the online tests: a simulated recording with dropouts and a belt-speed change, and
//! feeding a recording to the online path in blocks of seeded random sizes.
//!
//! Until the simulator has a belt-speed programme (branch `sim`), the speed change is made by
//! joining two runs of data set 1 of the paper plan (at 4020 N, the two speeds given) end to end
//! on one clock: the second run's times and encoder angle continue the first's, so the wheel
//! speed steps within one sample, the harshest change there is.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::online::{Block, Event, OnlinePreprocessor};
use slipsense::recording::Recording;
use slipsense::revolution::{PreprocessConfig, RunMeta};
use slipsense::sim::{self, Plan};

pub const SEED: u64 = 20_221_024;

/// The first `n` samples of `rec` (rig channels kept whole).
fn head(rec: &Recording, n: usize) -> Recording {
    let n = n.min(rec.t_s.len());
    Recording {
        name: rec.name.clone(),
        t_s: rec.t_s[..n].to_vec(),
        ax_g: rec.ax_g[..n].to_vec(),
        ay_g: rec.ay_g[..n].to_vec(),
        az_g: rec.az_g[..n].to_vec(),
        angle_deg: rec.angle_deg.as_ref().map(|a| a[..n].to_vec()),
        reference: rec.reference.clone(),
    }
}

/// Two runs of data set 1 at `speeds` km/h and 4020 N, with `dropouts` simulated gaps each,
/// each cut to its first `n` samples, joined on one clock.
pub fn joined(speeds: [f64; 2], n: usize, dropouts: u32) -> Recording {
    let mut plan = Plan::paper();
    plan.faults.dropouts = dropouts;
    plan.dataset[0].speeds_kmh = speeds.to_vec();
    let names = speeds.map(|v| format!("ds1_{v}kmh_4020n"));
    let specs = plan.runs();
    let run = |name: &str| {
        let i = specs.iter().position(|s| s.name == name).expect("run in the paper plan");
        head(&sim::simulate_run(&plan, &specs[i], i, SEED).expect("simulates").recording, n)
    };
    let (a, b) = (run(&names[0]), run(&names[1]));
    let dt = 1.0 / plan.daq_hz;
    let t_off = a.t_s.last().copied().unwrap_or(0.0) + dt - b.t_s[0];
    let mut out = a.clone();
    out.name = format!("{}+{}", names[0], names[1]);
    // One clock: sample k of the DAQ at k dt (both runs start on the grid).
    out.t_s.extend(b.t_s.iter().map(|t| t + t_off));
    out.ax_g.extend_from_slice(&b.ax_g);
    out.ay_g.extend_from_slice(&b.ay_g);
    out.az_g.extend_from_slice(&b.az_g);
    if let (Some(oa), Some(ba)) = (out.angle_deg.as_mut(), b.angle_deg.as_ref()) {
        let last = oa.last().copied().unwrap_or(0.0);
        let shift = last - ba[0];
        oa.extend(ba.iter().map(|v| (v + shift).rem_euclid(360.0)));
    }
    out
}

/// The recording without its encoder.
pub fn without_encoder(rec: &Recording) -> Recording {
    Recording { angle_deg: None, ..rec.clone() }
}

/// Feed `rec` to a new online pre-processor in blocks of random sizes `1..=max_block` drawn
/// from `seed`; returns the events and, for each, the samples fed when it came out.
pub fn feed(rec: &Recording, cfg: &PreprocessConfig, seed: u64, max_block: usize) -> (Vec<Event>, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut on = OnlinePreprocessor::new(cfg, RunMeta { run: rec.name.clone(), ..RunMeta::default() }).unwrap();
    let n = rec.t_s.len();
    let mut events = Vec::new();
    let mut at = Vec::new();
    let mut i = 0;
    while i < n {
        let k = rng.gen_range(1..=max_block).min(n - i);
        let r = i..i + k;
        let block = Block {
            t_s: &rec.t_s[r.clone()],
            ax_g: &rec.ax_g[r.clone()],
            ay_g: &rec.ay_g[r.clone()],
            az_g: &rec.az_g[r.clone()],
            angle_deg: rec.angle_deg.as_ref().map(|a| &a[r.clone()]),
        };
        on.push(&block).unwrap();
        i += k;
        while let Some(e) = on.next_event() {
            events.push(e);
            at.push(i);
        }
    }
    on.finish().unwrap();
    while let Some(e) = on.next_event() {
        events.push(e);
        at.push(n);
    }
    (events, at)
}

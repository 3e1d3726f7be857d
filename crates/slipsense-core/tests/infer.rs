//! The core's inference against its definitions, computed here by hand (the library's tests
//! hold it to R's fixtures and its own fits).

use slipsense_core::infer::{self, CutRule, InferError, Node};

fn logistic(s: f64) -> f64 {
    1.0 / (1.0 + (-s).exp())
}

#[test]
fn ann_is_neuralnet_compute_in_its_weight_layout() {
    // 2-2-1: per unit its bias, then a weight per input.
    let layers = [2usize, 2, 1];
    let x = [0.7, 0.2];
    let h0 = logistic(0.1 + 0.4 * 0.7 - 0.3 * 0.2);
    let h1 = logistic(-0.2 + 0.25 * 0.7 + 0.5 * 0.2);
    let mut scratch = [0.0; 4];
    assert_eq!(infer::ann_scratch(&layers[..]), 4);
    assert_eq!(infer::ann_weights(&layers[..]), Some(9));
    let w9 = [0.1, 0.4, -0.3, -0.2, 0.25, 0.5, 1.5, -2.0, 0.75];
    let got = infer::ann(&layers[..], &w9[..], &x, &mut scratch).unwrap();
    let want = 1.5 - 2.0 * h0 + 0.75 * h1;
    assert!((got - want).abs() < 1e-15, "{got} vs {want}");
    // Errors: weight count, inputs, scratch, non-finite input.
    let w = &w9[..8];
    assert!(matches!(infer::ann(&layers[..], w, &x, &mut scratch), Err(InferError::Malformed { .. })));
    assert_eq!(infer::ann(&layers[..], &w9[..], &[0.1], &mut scratch), Err(InferError::Inputs { expected: 2, got: 1 }));
    assert_eq!(infer::ann(&layers[..], &w9[..], &x, &mut scratch[..3]), Err(InferError::Scratch { needed: 4, got: 3 }));
    assert_eq!(infer::ann(&layers[..], &w9[..], &[f64::NAN, 0.0], &mut scratch), Err(InferError::NonFinite { col: 0 }));
    // Deeper: 3-4-3-1, by the layout's formula.
    let layers = [3usize, 4, 3, 1];
    let n = infer::ann_weights(&layers[..]).unwrap();
    assert_eq!(n, 4 * 4 + 5 * 3 + 4);
    let w: Vec<f64> = (0..n).map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.1).collect();
    let x = [0.3, -0.8, 0.5];
    let layer = |input: &[f64], off: usize, fo: usize, act: bool| -> Vec<f64> {
        let fi = input.len() + 1;
        (0..fo)
            .map(|j| {
                let s = w[off + fi * j] + (0..input.len()).map(|k| input[k] * w[off + fi * j + 1 + k]).sum::<f64>();
                if act {
                    logistic(s)
                } else {
                    s
                }
            })
            .collect()
    };
    let h1 = layer(&x, 0, 4, true);
    let h2 = layer(&h1, 16, 3, true);
    let out = layer(&h2, 31, 1, false)[0];
    let mut scratch = vec![0.0; infer::ann_scratch(&layers[..])];
    let got = infer::ann(&layers[..], &w[..], &x, &mut scratch).unwrap();
    assert!((got - out).abs() < 1e-14, "{got} vs {out}");
    // f32 within its precision.
    let w32: Vec<f32> = w.iter().map(|&v| v as f32).collect();
    let mut s32 = vec![0.0f32; scratch.len()];
    let g32 = infer::ann(&layers[..], &w32[..], &x.map(|v| v as f32), &mut s32).unwrap();
    assert!((g32 as f64 - out).abs() < 1e-5, "{g32} vs {out}");
}

/// x0 < 0.5 ? (x1 < 2 ? -1 : 1) : 3
fn nodes() -> Vec<Node<f64>> {
    let leaf = |v: f64| Node { value: v, ..Node::default() };
    vec![
        Node { feature: 0, threshold: 0.5, left: 1, right: 2, value: 0.0 },
        Node { feature: 1, threshold: 2.0, left: 3, right: 4, value: 0.0 },
        leaf(3.0),
        leaf(-1.0),
        leaf(1.0),
    ]
}

#[test]
fn trees_route_by_their_rule_and_ensembles_sum_or_average() {
    let t = [nodes()];
    let less = (CutRule::Less, &t[..]);
    let le = (CutRule::LessOrEqual, &t[..]);
    assert_eq!(infer::tree(&less, 0, &[0.2, 1.0]), Ok(-1.0));
    assert_eq!(infer::tree(&less, 0, &[0.2, 2.0]), Ok(1.0), "gbm: equal goes right");
    assert_eq!(infer::tree(&le, 0, &[0.2, 2.0]), Ok(-1.0), "randomForest: equal goes left");
    assert_eq!(infer::tree(&less, 0, &[0.5, 0.0]), Ok(3.0));
    let two = [nodes(), vec![Node { value: 0.25, ..Node::default() }]];
    let f = (CutRule::Less, &two[..]);
    assert_eq!(infer::gbm(&f, 10.0, 2, &[0.2, 1.0]), Ok(10.0 - 1.0 + 0.25));
    assert_eq!(infer::rf(&f, 2, &[0.9, 1.0]), Ok((3.0 + 0.25) / 2.0));
    assert_eq!(infer::rf(&f, 2, &[0.9]), Err(InferError::Inputs { expected: 2, got: 1 }));
    assert_eq!(infer::gbm(&f, 0.0, 2, &[0.9, f64::INFINITY]), Err(InferError::NonFinite { col: 1 }));
    // A child that points back, or past the end, or a split on a missing input: errors.
    let mut cyc = nodes();
    cyc[1].left = 1;
    let c = [cyc];
    assert!(matches!(infer::tree(&(CutRule::Less, &c[..]), 0, &[0.2, 1.0]), Err(InferError::Malformed { .. })));
    let mut past = nodes();
    past[0].right = 9;
    let p = [past];
    assert!(matches!(infer::tree(&(CutRule::Less, &p[..]), 0, &[0.9, 1.0]), Err(InferError::Malformed { .. })));
    assert!(matches!(infer::tree(&less, 0, &[0.2]), Err(InferError::Malformed { .. })));
    let none: [Vec<Node<f64>>; 0] = [];
    assert!(matches!(infer::rf(&(CutRule::Less, &none[..]), 0, &[]), Err(InferError::Malformed { .. })));
}

#[test]
fn min_max_scales_and_zeroes_constant_columns() {
    let (lo, hi) = ([0.0, 2.0, 5.0], [10.0, 4.0, 5.0]);
    let mut out = [0.0; 3];
    infer::min_max(&lo[..], &hi[..], &[2.5, 5.0, 7.0], &mut out).unwrap();
    assert_eq!(out, [0.25, 1.5, 0.0]);
    assert_eq!(infer::min_max(&lo[..], &hi[..], &[1.0], &mut out), Err(InferError::Inputs { expected: 3, got: 1 }));
}

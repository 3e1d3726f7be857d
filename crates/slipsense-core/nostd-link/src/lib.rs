//! A sensor firmware's view of slipsense-core: `#![no_std]`, no heap, `panic = "abort"`, the
//! core's paths behind C symbols (the link test checks the artefact holds nothing of `std`).

#![no_std]
#![no_main]

use slipsense_core::filter::{self, BackwardStart};
use slipsense_core::infer::{self, CutRule, Node};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// Samples of the stream's block, at most.
const BLOCK: usize = 256;

/// The zero-phase filter of one block in `f32`, streamed: forward from the block's head, a cut
/// backward pass. Returns 0, or -1 on an error.
///
/// # Safety
/// `x` and `out` point to `n` values, `sos` to `n_sec` sections of 6.
#[no_mangle]
pub unsafe extern "C" fn slipsense_filter_f32(
    sos: *const [f32; 6],
    n_sec: usize,
    x: *const f32,
    out: *mut f32,
    n: usize,
) -> i32 {
    const MAX_SEC: usize = 4;
    if n_sec == 0 || n_sec > MAX_SEC || n > BLOCK {
        return -1;
    }
    // SAFETY: the caller's promise.
    let (sos, x, out) = unsafe {
        (
            core::slice::from_raw_parts(sos, n_sec),
            core::slice::from_raw_parts(x, n),
            core::slice::from_raw_parts_mut(out, n),
        )
    };
    let (mut zi, mut state, mut back) = ([[0.0f32; 2]; MAX_SEC], [[0.0f32; 2]; MAX_SEC], [[0.0f32; 2]; MAX_SEC]);
    let (zi, state, back) = (&mut zi[..n_sec], &mut state[..n_sec], &mut back[..n_sec]);
    let mut scratch = [0.0f32; 3 * (2 * MAX_SEC + 1)];
    let ok = filter::zi(sos, zi)
        .and_then(|_| filter::forward_state_at_start(sos, zi, x, state))
        .map(|_| {
            out.copy_from_slice(x);
            filter::filter_in_place(sos, state, out);
        })
        .and_then(|_| filter::backward(sos, zi, out, BackwardStart::Cut, back, &mut scratch));
    if ok.is_ok() {
        0
    } else {
        -1
    }
}

/// The whole-signal zero-phase filter in `f64` (batch's). Returns 0, or -1 on an error.
///
/// # Safety
/// `x` and `out` point to `n` values, `sos` to two sections of 6.
#[no_mangle]
pub unsafe extern "C" fn slipsense_filtfilt3_f64(
    sos: *const [[f64; 6]; 2],
    x: *const f64,
    out: *mut f64,
    n: usize,
) -> i32 {
    // SAFETY: the caller's promise.
    let (sos, x, out) = unsafe { (&*sos, core::slice::from_raw_parts(x, n), core::slice::from_raw_parts_mut(out, n)) };
    let mut zi = [[0.0; 2]; 2];
    let mut state = [[0.0; 2]; 2];
    let mut scratch = [0.0; 15];
    let ok = filter::zi(sos, &mut zi).and_then(|_| filter::filtfilt(sos, &zi, x, out, &mut state, &mut scratch));
    if ok.is_ok() {
        0
    } else {
        -1
    }
}

/// An ANN's estimate in `f32` (layers as `u32`s). NaN on an error.
///
/// # Safety
/// The pointers point to `n_layers`, `n_w` and `n_x` values.
#[no_mangle]
pub unsafe extern "C" fn slipsense_ann_f32(
    layers: *const usize,
    n_layers: usize,
    w: *const f32,
    n_w: usize,
    x: *const f32,
    n_x: usize,
) -> f32 {
    // SAFETY: the caller's promise.
    let (layers, w, x) = unsafe {
        (
            core::slice::from_raw_parts(layers, n_layers),
            core::slice::from_raw_parts(w, n_w),
            core::slice::from_raw_parts(x, n_x),
        )
    };
    let mut scratch = [0.0f32; 64];
    infer::ann(layers, w, x, &mut scratch).unwrap_or(f32::NAN)
}

/// A GBM's (`gbm = 1`) or an RF's estimate in `f32` over trees of `per_tree` nodes each. NaN on
/// an error.
///
/// # Safety
/// The pointers point to `n_trees * per_tree` nodes and `n_x` inputs.
#[no_mangle]
pub unsafe extern "C" fn slipsense_trees_f32(
    nodes: *const Node<f32>,
    n_trees: usize,
    per_tree: usize,
    gbm: i32,
    init: f32,
    x: *const f32,
    n_x: usize,
) -> f32 {
    // SAFETY: the caller's promise.
    let (nodes, x) =
        unsafe { (core::slice::from_raw_parts(nodes, n_trees * per_tree), core::slice::from_raw_parts(x, n_x)) };
    let trees = Chunked { nodes, per_tree, rule: if gbm != 0 { CutRule::Less } else { CutRule::LessOrEqual } };
    let r = if gbm != 0 { infer::gbm(&trees, init, n_x, x) } else { infer::rf(&trees, n_x, x) };
    r.unwrap_or(f32::NAN)
}

/// Trees stored back to back, `per_tree` nodes each.
struct Chunked<'a> {
    nodes: &'a [Node<f32>],
    per_tree: usize,
    rule: CutRule,
}

impl infer::Forest<f32> for Chunked<'_> {
    fn n_trees(&self) -> usize {
        self.nodes.len().checked_div(self.per_tree).unwrap_or(0)
    }
    fn rule(&self, _: usize) -> CutRule {
        self.rule
    }
    fn node(&self, t: usize, i: usize) -> Option<Node<f32>> {
        if i >= self.per_tree {
            return None;
        }
        self.nodes.get(t.checked_mul(self.per_tree)?.checked_add(i)?).copied()
    }
}

//! Fused CPU LSTM over a padded time-major batch: forward that keeps what backpropagation
//! through time needs, and the matching backward into the flat gradient buffer.
//!
//! Expressed as burn ops, one LSTM step is ~12 element-wise kernels forward and ~25 backward,
//! each a full pass over memory; here a step is one matrix product plus one fused loop, and the
//! weight gradients of all steps are one large product after the loop (or, with the backward's
//! products on AMX tiles, one product per step inside it).

use rayon::prelude::*;

use crate::bf16::matmul_bf16;
use crate::config::MatmulPrecision;
use crate::kernels::{cell_backward, cell_forward};
use crate::linalg::{add_at_b, concat_columns, give, matmul, take, take_zeroed, Weight};
use crate::params::{LstmSpec, ModelSpec};

/// Rows per parallel task of the element-wise cell loops.
const ROWS: usize = 64;

/// Forward activations of one sequence batch.
pub struct LstmTape {
    pub t_len: usize,
    pub n: usize,
    pub hidden: usize,
    /// The state entering step t for t = 0..T, then the last output: `[h0, h_0, .., h_{T-1}]`,
    /// `(T+1)·n·hidden`. Where an episode begins at step t (`resets`), its row at t is zero.
    pub h: Vec<f32>,
    /// Cell states laid out like `h`, zero where `h` is.
    pub c: Vec<f32>,
    /// Outputs of all steps when there are resets (then `h` holds zeros where an output was
    /// not passed on); without resets the outputs are `h[n·hidden..]`.
    pub out: Option<Vec<f32>>,
    /// The forward's `resets`, which the backward must apply again.
    pub resets: Vec<bool>,
    /// Activated gates (i, f, g, o) per step, `T·n·4·hidden`.
    pub gates: Vec<f32>,
    /// tanh of the cell state per step, `T·n·hidden`.
    pub tanh_c: Vec<f32>,
}

/// The backward's products on AMX tiles: bf16 asked for and the CPU has them.
fn on_tiles(spec: &ModelSpec) -> bool {
    spec.backward_matmul == MatmulPrecision::Bf16 && crate::bf16::amx_available()
}

impl LstmTape {
    /// Outputs of all steps, `[T·n × hidden]` time-major.
    pub fn output(&self) -> &[f32] {
        match &self.out {
            Some(o) => o,
            None => &self.h[self.n * self.hidden..],
        }
    }
}

/// Whether sequence `s` starts a new episode at step `t` (its state entering `t` is zero).
/// `resets` is `[T·n]` time-major, or empty for none; entries at t = 0 are not read, the
/// initial state says what enters step 0.
#[inline]
pub(crate) fn resets_at(resets: &[bool], t: usize, n: usize) -> Option<&[bool]> {
    (t > 0 && !resets.is_empty()).then(|| &resets[t * n..(t + 1) * n]).filter(|r| r.contains(&true))
}

/// Runs the LSTM over `x` (`[T·n × input]`, time-major) from `(h0, c0)` (zeros if `None`).
/// `resets` (`[T·n]` or empty) zeroes a sequence's state where an episode begins inside it, so
/// whole rollouts run as one sequence each instead of as padded segments.
#[allow(clippy::too_many_arguments)]
pub fn forward(spec: &ModelSpec, p: &[f32], l: &LstmSpec, x: &[f32], t_len: usize, n: usize, h0: Option<&[f32]>, c0: Option<&[f32]>, resets: &[bool]) -> LstmTape {
    assert!(resets.is_empty() || resets.len() == t_len * n, "resets: {} entries for {t_len} steps of {n} sequences", resets.len());
    let hd = l.hidden;
    let g4 = 4 * hd;
    let nh = n * hd;
    let mut h = take((t_len + 1) * nh);
    let mut c = take((t_len + 1) * nh);
    match h0 {
        Some(h0) => h[..nh].copy_from_slice(h0),
        None => h[..nh].fill(0.0),
    }
    match c0 {
        Some(c0) => c[..nh].copy_from_slice(c0),
        None => c[..nh].fill(0.0),
    }
    let mut gates = take(t_len * n * g4);
    let mut tanh_c = take(t_len * nh);
    let (bi, bh) = (spec.slice(p, l.b_ih), spec.slice(p, l.b_hh));
    let bias: Vec<f32> = bi.iter().zip(bh).map(|(a, b)| a + b).collect();
    // Input projection of every step at once; the cell adds the bias (one pass over the gates less).
    matmul(&mut gates, x, spec.slice(p, l.w_ih), t_len * n, l.input, g4, false, true, false);
    let w_hh = spec.slice(p, l.w_hh);
    let mut out = (!resets.is_empty()).then(|| take(t_len * nh));
    for t in 0..t_len {
        let g = &mut gates[t * n * g4..(t + 1) * n * g4];
        let (h_prev, h_next) = h[t * nh..(t + 2) * nh].split_at_mut(nh);
        // The outputs of step t − 1 are kept; what enters step t is zero where an episode begins.
        if let Some(out) = out.as_mut().filter(|_| t > 0) {
            out[(t - 1) * nh..t * nh].copy_from_slice(h_prev);
        }
        if let Some(r) = resets_at(resets, t, n) {
            let c_prev = &mut c[t * nh..(t + 1) * nh];
            for (s, _) in r.iter().enumerate().filter(|(_, &r)| r) {
                h_prev[s * hd..(s + 1) * hd].fill(0.0);
                c_prev[s * hd..(s + 1) * hd].fill(0.0);
            }
        }
        matmul(g, h_prev, w_hh, n, hd, g4, false, true, true);
        let (c_prev, c_next) = c[t * nh..(t + 2) * nh].split_at_mut(nh);
        let tc = &mut tanh_c[t * nh..(t + 1) * nh];
        g.par_chunks_mut(ROWS * g4)
            .zip(h_next.par_chunks_mut(ROWS * hd))
            .zip(c_next.par_chunks_mut(ROWS * hd).zip(c_prev.par_chunks(ROWS * hd)))
            .zip(tc.par_chunks_mut(ROWS * hd))
            .for_each(|(((g, h), (c, cp)), tc)| cell_forward(g, Some(&bias), cp, c, h, tc, hd));
    }
    if let Some(out) = out.as_mut() {
        out[(t_len - 1) * nh..].copy_from_slice(&h[t_len * nh..]);
    }
    LstmTape { t_len, n, hidden: hd, h, c, out, resets: resets.to_vec(), gates, tanh_c }
}

/// Backpropagation through time: adds dL/dW_ih, dL/dW_hh, dL/db_ih, dL/db_hh to `grads`
/// given `d_out = dL/d(output)` (`[T·n × hidden]`). Inputs and initial states get no gradient.
/// Where the forward reset a state, no gradient crosses back (`tape.resets`).
pub fn backward(spec: &ModelSpec, p: &[f32], l: &LstmSpec, tape: &LstmTape, x: &[f32], d_out: &[f32], grads: &mut [f32]) {
    let (t_len, n, hd) = (tape.t_len, tape.n, tape.hidden);
    let g4 = 4 * hd;
    let nh = n * hd;
    let prec = spec.backward_matmul;
    let w_hh = Weight::new(prec, spec.slice(p, l.w_hh), g4, hd, false);
    let tiles = on_tiles(spec);
    // dL/d(pre-activation gates): of every step for the products after the loop, or, on tiles,
    // of the current step only (its products run inside the loop).
    let mut dg = take(if tiles { n * g4 } else { t_len * n * g4 });
    let mut dh_next = take_zeroed(nh);
    let mut dc_next = take_zeroed(nh);
    // Column sums of each step's dg, per block of ROWS rows, summed in order at the end (the
    // bias gradient). Taken while a block is in cache instead of in another pass over all of dg,
    // and in fixed blocks, so the result does not depend on rayon's work stealing.
    let blocks = n.div_ceil(ROWS);
    let mut partial = take_zeroed(t_len * blocks * g4);
    // On tiles the weight gradients are summed step by step, Σ_t [x_t | 0 | h_{t-1}]ᵀ · dg_t, while
    // dg_t is in cache: `step_in` holds the step's inputs (the input padded to a whole tile
    // slice, then the state), `step_grads` the sum, `[width × 4·hidden]`.
    let x_width = l.input.div_ceil(32) * 32;
    let width = x_width + hd;
    assert_eq!(x.len(), t_len * n * l.input, "lstm backward: x holds {} floats for {} rows of {}", x.len(), t_len * n, l.input);
    let mut step_in = tiles.then(|| take_zeroed(n * width));
    let mut step_grads = tiles.then(|| take_zeroed(width * g4));
    for t in (0..t_len).rev() {
        let a = &tape.gates[t * n * g4..(t + 1) * n * g4];
        let c_prev = &tape.c[t * nh..(t + 1) * nh];
        let tc = &tape.tanh_c[t * nh..(t + 1) * nh];
        let dgt = if tiles { &mut dg[..] } else { &mut dg[t * n * g4..(t + 1) * n * g4] };
        let d_out_t = &d_out[t * nh..(t + 1) * nh];
        dgt.par_chunks_mut(ROWS * g4)
            .zip(dc_next.par_chunks_mut(ROWS * hd))
            .zip(a.par_chunks(ROWS * g4).zip(c_prev.par_chunks(ROWS * hd)))
            .zip(tc.par_chunks(ROWS * hd).zip(d_out_t.par_chunks(ROWS * hd).zip(dh_next.par_chunks(ROWS * hd))))
            .zip(partial[t * blocks * g4..(t + 1) * blocks * g4].par_chunks_mut(g4))
            .for_each(|((((dg, dc), (a, cp)), (tc, (d_out, dh_next))), sum)| cell_backward(a, cp, tc, d_out, dh_next, dc, dg, sum, hd));
        if t > 0 {
            w_hh.mul(&mut dh_next, dgt, n, false);
        }
        if let (Some(rows), Some(tw)) = (step_in.as_mut(), step_grads.as_mut()) {
            let (x_t, h_t) = (&x[t * n * l.input..(t + 1) * n * l.input], &tape.h[t * nh..(t + 1) * nh]);
            rows.par_chunks_mut(width * ROWS).zip(x_t.par_chunks(l.input * ROWS).zip(h_t.par_chunks(hd * ROWS))).for_each(|(d, (x, h))| {
                for (d, (x, h)) in d.chunks_exact_mut(width).zip(x.chunks_exact(l.input).zip(h.chunks_exact(hd))) {
                    d[..l.input].copy_from_slice(x);
                    d[x_width..].copy_from_slice(h);
                }
            });
            matmul_bf16(tw, rows, dgt, width, n, g4, true, false, true);
        }
        // A state zeroed at the start of an episode passes no gradient back to the step before.
        if let Some(r) = resets_at(&tape.resets, t, n) {
            for (s, _) in r.iter().enumerate().filter(|(_, &r)| r) {
                dh_next[s * hd..(s + 1) * hd].fill(0.0);
                dc_next[s * hd..(s + 1) * hd].fill(0.0);
            }
        }
    }
    let rows = t_len * n;
    let off = |i: usize| spec.params[i].offset..spec.params[i].offset + spec.params[i].len;
    let (gih, ghh) = (off(l.w_ih), off(l.w_hh));
    if let (Some(rows), Some(tw)) = (step_in, step_grads) {
        let inp = l.input;
        for r in 0..g4 {
            for f in 0..inp {
                grads[gih.start + r * inp + f] += tw[f * g4 + r];
            }
            for q in 0..hd {
                grads[ghh.start + r * hd + q] += tw[(x_width + q) * g4 + r];
            }
        }
        give(tw);
        give(rows);
        return finish_bias(spec, l, partial, g4, grads, [dg, dh_next, dc_next]);
    }
    // Both weight gradients from one product, dgᵀ·[x | h]: its (input + hidden)-wide operand
    // fills gemm's 64-row blocks better than a 47- and a 64-wide one do apart, and dg is
    // streamed once instead of twice (`benchmarks.md`, session 16), which pays for the copy.
    let (inp, w) = (l.input, l.input + hd);
    let xh = concat_columns(x, inp, &tape.h[..rows * hd], hd);
    let mut gw = take_zeroed(g4 * w);
    add_at_b(prec, &mut gw, &dg, &xh, rows, g4, w);
    for (r, row) in gw.chunks_exact(w).enumerate() {
        grads[gih.start + r * inp..gih.start + (r + 1) * inp].iter_mut().zip(&row[..inp]).for_each(|(g, d)| *g += d);
        grads[ghh.start + r * hd..ghh.start + (r + 1) * hd].iter_mut().zip(&row[inp..]).for_each(|(g, d)| *g += d);
    }
    give(xh);
    give(gw);
    finish_bias(spec, l, partial, g4, grads, [dg, dh_next, dc_next]);
}

/// Adds the bias gradients (the block sums of dg, in order) and returns the backward's buffers.
fn finish_bias(spec: &ModelSpec, l: &LstmSpec, partial: Vec<f32>, g4: usize, grads: &mut [f32], buffers: [Vec<f32>; 3]) {
    let off = |i: usize| spec.params[i].offset..spec.params[i].offset + spec.params[i].len;
    let mut db = vec![0.0f32; g4];
    for s in partial.chunks_exact(g4) {
        db.iter_mut().zip(s).for_each(|(a, b)| *a += b);
    }
    for idx in [l.b_ih, l.b_hh] {
        grads[off(idx)].iter_mut().zip(&db).for_each(|(g, d)| *g += d);
    }
    for v in buffers {
        give(v);
    }
    give(partial);
}

impl Drop for LstmTape {
    fn drop(&mut self) {
        for v in [&mut self.h, &mut self.c, &mut self.gates, &mut self.tanh_c] {
            give(std::mem::take(v));
        }
        if let Some(o) = self.out.take() {
            give(o);
        }
    }
}

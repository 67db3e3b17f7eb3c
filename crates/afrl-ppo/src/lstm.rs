//! Fused CPU LSTM over a padded time-major batch: forward that keeps what backpropagation
//! through time needs, and the matching backward into the flat gradient buffer.
//!
//! Expressed as burn ops, one LSTM step is ~12 element-wise kernels forward and ~25 backward,
//! each a full pass over memory; here a step is one matrix product plus one fused loop, and the
//! weight gradients of all steps are two large products after the loop.

use rayon::prelude::*;

use crate::linalg::{matmul, sigmoid};
use crate::params::{LstmSpec, ModelSpec};

/// Forward activations of one sequence batch.
pub struct LstmTape {
    pub t_len: usize,
    pub n: usize,
    pub hidden: usize,
    /// `h_{t-1}` for t = 0..=T, i.e. `[h0, h_0, .., h_{T-1}]`, `(T+1)·n·hidden`.
    pub h: Vec<f32>,
    /// Cell states laid out like `h`.
    pub c: Vec<f32>,
    /// Activated gates (i, f, g, o) per step, `T·n·4·hidden`.
    pub gates: Vec<f32>,
}

impl LstmTape {
    /// Outputs of all steps, `[T·n × hidden]` time-major.
    pub fn output(&self) -> &[f32] {
        &self.h[self.n * self.hidden..]
    }
}

/// Runs the LSTM over `x` (`[T·n × input]`, time-major) from `(h0, c0)` (zeros if `None`).
#[allow(clippy::too_many_arguments)]
pub fn forward(spec: &ModelSpec, p: &[f32], l: &LstmSpec, x: &[f32], t_len: usize, n: usize, h0: Option<&[f32]>, c0: Option<&[f32]>) -> LstmTape {
    let hd = l.hidden;
    let g4 = 4 * hd;
    let nh = n * hd;
    let mut h = vec![0.0f32; (t_len + 1) * nh];
    let mut c = vec![0.0f32; (t_len + 1) * nh];
    if let Some(h0) = h0 {
        h[..nh].copy_from_slice(h0);
    }
    if let Some(c0) = c0 {
        c[..nh].copy_from_slice(c0);
    }
    let mut gates = vec![0.0f32; t_len * n * g4];
    let (bi, bh) = (spec.slice(p, l.b_ih), spec.slice(p, l.b_hh));
    let bias: Vec<f32> = bi.iter().zip(bh).map(|(a, b)| a + b).collect();
    gates.par_chunks_mut(g4).for_each(|row| row.copy_from_slice(&bias));
    // input projection of every step at once
    matmul(&mut gates, x, spec.slice(p, l.w_ih), t_len * n, l.input, g4, false, true, true);
    let w_hh = spec.slice(p, l.w_hh);
    for t in 0..t_len {
        let g = &mut gates[t * n * g4..(t + 1) * n * g4];
        let (h_prev, h_next) = h[t * nh..(t + 2) * nh].split_at_mut(nh);
        matmul(g, h_prev, w_hh, n, hd, g4, false, true, true);
        let (c_prev, c_next) = c[t * nh..(t + 2) * nh].split_at_mut(nh);
        g.par_chunks_mut(g4)
            .zip(h_next.par_chunks_mut(hd))
            .zip(c_next.par_chunks_mut(hd).zip(c_prev.par_chunks(hd)))
            .for_each(|((g, h), (c, cp))| {
                for j in 0..hd {
                    let i = sigmoid(g[j]);
                    let f = sigmoid(g[hd + j]);
                    let gg = g[2 * hd + j].tanh();
                    let o = sigmoid(g[3 * hd + j]);
                    g[j] = i;
                    g[hd + j] = f;
                    g[2 * hd + j] = gg;
                    g[3 * hd + j] = o;
                    c[j] = f * cp[j] + i * gg;
                    h[j] = o * c[j].tanh();
                }
            });
    }
    LstmTape { t_len, n, hidden: hd, h, c, gates }
}

/// Backpropagation through time: adds dL/dW_ih, dL/dW_hh, dL/db_ih, dL/db_hh to `grads`
/// given `d_out = dL/d(output)` (`[T·n × hidden]`). Inputs and initial states get no gradient.
pub fn backward(spec: &ModelSpec, p: &[f32], l: &LstmSpec, tape: &LstmTape, x: &[f32], d_out: &[f32], grads: &mut [f32]) {
    let (t_len, n, hd) = (tape.t_len, tape.n, tape.hidden);
    let g4 = 4 * hd;
    let nh = n * hd;
    let w_hh = spec.slice(p, l.w_hh);
    // dL/d(pre-activation gates) of every step
    let mut dg = vec![0.0f32; t_len * n * g4];
    let mut dh_next = vec![0.0f32; nh];
    let mut dc_next = vec![0.0f32; nh];
    for t in (0..t_len).rev() {
        let gt = &tape.gates[t * n * g4..(t + 1) * n * g4];
        let c_prev = &tape.c[t * nh..(t + 1) * nh];
        let c_t = &tape.c[(t + 1) * nh..(t + 2) * nh];
        let dout = &d_out[t * nh..(t + 1) * nh];
        let dgt = &mut dg[t * n * g4..(t + 1) * n * g4];
        dgt.par_chunks_mut(g4)
            .zip(dc_next.par_chunks_mut(hd))
            .enumerate()
            .for_each(|(r, (dgr, dcn))| {
                let g = &gt[r * g4..(r + 1) * g4];
                for j in 0..hd {
                    let k = r * hd + j;
                    let (i, f, gg, o) = (g[j], g[hd + j], g[2 * hd + j], g[3 * hd + j]);
                    let tc = c_t[k].tanh();
                    let dh = dout[k] + dh_next[k];
                    let dc = dh * o * (1.0 - tc * tc) + dcn[j];
                    dgr[j] = dc * gg * i * (1.0 - i);
                    dgr[hd + j] = dc * c_prev[k] * f * (1.0 - f);
                    dgr[2 * hd + j] = dc * i * (1.0 - gg * gg);
                    dgr[3 * hd + j] = dh * tc * o * (1.0 - o);
                    dcn[j] = dc * f;
                }
            });
        if t > 0 {
            matmul(&mut dh_next, dgt, w_hh, n, g4, hd, false, false, false);
        }
    }
    let rows = t_len * n;
    let off = |i: usize| spec.params[i].offset..spec.params[i].offset + spec.params[i].len;
    matmul(&mut grads[off(l.w_hh)], &dg, &tape.h[..rows * hd], g4, rows, hd, true, false, true);
    matmul(&mut grads[off(l.w_ih)], &dg, x, g4, rows, l.input, true, false, true);
    // Fixed blocks summed in order: the result must not depend on rayon's work stealing.
    let partial: Vec<Vec<f32>> = dg
        .par_chunks(g4 * 256)
        .map(|block| {
            let mut s = vec![0.0f32; g4];
            for row in block.chunks(g4) {
                s.iter_mut().zip(row).for_each(|(a, b)| *a += b);
            }
            s
        })
        .collect();
    let mut db = vec![0.0f32; g4];
    for s in &partial {
        db.iter_mut().zip(s).for_each(|(a, b)| *a += b);
    }
    for idx in [l.b_ih, l.b_hh] {
        grads[off(idx)].iter_mut().zip(&db).for_each(|(g, d)| *g += d);
    }
}

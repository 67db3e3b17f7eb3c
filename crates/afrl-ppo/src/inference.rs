//! Plain-Rust forward pass used while collecting rollouts (no autodiff bookkeeping, one step of
//! the recurrence per call). Internal to the learner; tests check it equals the burn graph.

use rayon::prelude::*;

use crate::kernels::cell_forward;
use crate::kernels::elu_inplace;
use crate::linalg::matmul;
use crate::params::{LinearSpec, ModelSpec, NetSpec};

/// Recurrent state of one network for every environment (`[n × hidden]` each).
#[derive(Clone, Debug, PartialEq)]
pub struct Memory {
    pub hidden: usize,
    pub h: Vec<f32>,
    pub c: Vec<f32>,
}

impl Memory {
    pub fn zeros(n: usize, hidden: usize) -> Self {
        Self { hidden, h: vec![0.0; n * hidden], c: vec![0.0; n * hidden] }
    }

    /// Zero the state of every environment whose episode just ended.
    pub fn reset_done(&mut self, dones: &[bool]) {
        let hd = self.hidden;
        for (e, &d) in dones.iter().enumerate() {
            if d {
                self.h[e * hd..(e + 1) * hd].fill(0.0);
                self.c[e * hd..(e + 1) * hd].fill(0.0);
            }
        }
    }
}

/// `out[n×o] = x[n×i] · Wᵀ + b`, optionally followed by ELU.
pub fn linear(spec: &ModelSpec, p: &[f32], lin: &LinearSpec, x: &[f32], n: usize, out: &mut Vec<f32>, act: bool) {
    let o = lin.output;
    out.clear();
    out.resize(n * o, 0.0);
    let b = spec.slice(p, lin.bias);
    for row in out.chunks_mut(o) {
        row.copy_from_slice(b);
    }
    matmul(out, x, spec.slice(p, lin.weight), n, lin.input, o, false, true, true);
    if act {
        out.par_chunks_mut(4096).for_each(elu_inplace);
    }
}

/// One LSTM step in PyTorch's gate order (i, f, g, o); updates `mem` in place and leaves the new
/// hidden state in `mem.h`.
pub fn lstm_step(spec: &ModelSpec, p: &[f32], net: &NetSpec, x: &[f32], n: usize, mem: &mut Memory, gates: &mut Vec<f32>) {
    let l = net.lstm.as_ref().expect("network has no LSTM");
    let hd = l.hidden;
    let g4 = 4 * hd;
    gates.clear();
    gates.resize(n * g4, 0.0);
    let (bi, bh) = (spec.slice(p, l.b_ih), spec.slice(p, l.b_hh));
    for row in gates.chunks_mut(g4) {
        for ((r, a), b) in row.iter_mut().zip(bi).zip(bh) {
            *r = a + b;
        }
    }
    matmul(gates, x, spec.slice(p, l.w_ih), n, l.input, g4, false, true, true);
    matmul(gates, &mem.h, spec.slice(p, l.w_hh), n, hd, g4, false, true, true);
    let c_prev = mem.c.clone();
    let mut tc = vec![0.0f32; n * hd];
    gates
        .par_chunks_mut(64 * g4)
        .zip(mem.h.par_chunks_mut(64 * hd))
        .zip(mem.c.par_chunks_mut(64 * hd).zip(c_prev.par_chunks(64 * hd)))
        .zip(tc.par_chunks_mut(64 * hd))
        .for_each(|(((g, h), (c, cp)), tc)| cell_forward(g, None, cp, c, h, tc, hd));
}

/// Network output for one time step of `n` environments (`mem` is required iff the net has an LSTM).
pub fn net_step(spec: &ModelSpec, p: &[f32], net: &NetSpec, x: &[f32], n: usize, mem: Option<&mut Memory>) -> Vec<f32> {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut cur: &[f32] = x;
    if net.lstm.is_some() {
        let mem = mem.expect("recurrent network needs its memory");
        lstm_step(spec, p, net, x, n, mem, &mut a);
        a.clear();
        a.extend_from_slice(&mem.h);
        cur = &a;
    }
    let last = net.layers.len() - 1;
    for (k, lin) in net.layers.iter().enumerate() {
        linear(spec, p, lin, cur, n, &mut b, k < last);
        std::mem::swap(&mut a, &mut b);
        cur = &a;
    }
    a
}

//! A whole network (LSTM memory + ELU MLP head) as fused CPU kernels with a hand-written
//! backward. Used for the CPU training graph: its output enters burn as a leaf, burn
//! differentiates the PPO loss down to that leaf, and `backward` takes it from there.

use rayon::prelude::*;

use crate::kernels::{add_rows, elu_backward, elu_inplace};
use crate::linalg::{add_at_b, give, matmul, product, take};
use crate::lstm::{self, LstmTape};
use crate::params::{ModelSpec, NetSpec};

pub struct NetTape {
    rows: usize,
    lstm: Option<LstmTape>,
    /// Input of every Linear after the first (ELU outputs), `rows × width`.
    acts: Vec<Vec<f32>>,
    pub out: Vec<f32>,
}

impl Drop for NetTape {
    fn drop(&mut self) {
        for v in self.acts.drain(..) {
            give(v);
        }
        give(std::mem::take(&mut self.out));
    }
}

/// Forward over `t_len × n_seq` time-major rows of `x`; `resets` as in `lstm::forward`.
#[allow(clippy::too_many_arguments)]
pub fn forward(spec: &ModelSpec, p: &[f32], net: &NetSpec, x: &[f32], t_len: usize, n_seq: usize, h0: Option<&[f32]>, c0: Option<&[f32]>, resets: &[bool]) -> NetTape {
    let rows = t_len * n_seq;
    let lstm = net.lstm.as_ref().map(|l| lstm::forward(spec, p, l, x, t_len, n_seq, h0, c0, resets));
    let mut acts: Vec<Vec<f32>> = Vec::new();
    let last = net.layers.len() - 1;
    let mut out = Vec::new();
    for (k, lin) in net.layers.iter().enumerate() {
        let input: &[f32] = match (k, &lstm) {
            (0, Some(t)) => t.output(),
            (0, None) => x,
            _ => &acts[k - 1],
        };
        let mut y = take(rows * lin.output);
        let b = spec.slice(p, lin.bias);
        y.par_chunks_mut(lin.output * 256).for_each(|blk| blk.chunks_mut(lin.output).for_each(|r| r.copy_from_slice(b)));
        matmul(&mut y, input, spec.slice(p, lin.weight), rows, lin.input, lin.output, false, true, true);
        if k < last {
            y.par_chunks_mut(4096).for_each(elu_inplace);
            acts.push(y);
        } else {
            out = y;
        }
    }
    NetTape { rows, lstm, acts, out }
}

/// Adds the parameter gradients of the network to `grads` given dL/d(output).
pub fn backward(spec: &ModelSpec, p: &[f32], net: &NetSpec, tape: &NetTape, x: &[f32], d_out: &[f32], grads: &mut [f32]) {
    let rows = tape.rows;
    let off = |i: usize| spec.params[i].offset..spec.params[i].offset + spec.params[i].len;
    let mut dy = take(d_out.len());
    dy.copy_from_slice(d_out);
    for k in (0..net.layers.len()).rev() {
        let lin = &net.layers[k];
        let input: &[f32] = match (k, &tape.lstm) {
            (0, Some(t)) => t.output(),
            (0, None) => x,
            _ => &tape.acts[k - 1],
        };
        add_at_b(spec.backward_matmul, &mut grads[off(lin.weight)], &dy, input, rows, lin.output, lin.input);
        let partial: Vec<Vec<f32>> = dy
            .par_chunks(lin.output * 1024)
            .map(|blk| {
                let mut s = vec![0.0f32; lin.output];
                add_rows(&mut s, blk);
                s
            })
            .collect();
        let gb = &mut grads[off(lin.bias)];
        for s in &partial {
            gb.iter_mut().zip(s).for_each(|(a, b)| *a += b);
        }
        if k == 0 && tape.lstm.is_none() {
            break;
        }
        let mut dx = take(rows * lin.input);
        product(spec.backward_matmul, &mut dx, &dy, spec.slice(p, lin.weight), rows, lin.output, lin.input, false, false, false);
        if k > 0 {
            dx.par_chunks_mut(4096).zip(input.par_chunks(4096)).for_each(|(d, a)| elu_backward(d, a));
        }
        give(std::mem::replace(&mut dy, dx));
    }
    if let (Some(l), Some(t)) = (&net.lstm, &tape.lstm) {
        lstm::backward(spec, p, l, t, x, &dy, grads);
    }
    give(dy);
}

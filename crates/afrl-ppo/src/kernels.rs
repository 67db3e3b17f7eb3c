//! Element-wise kernels of the LSTM cell, written as plain slice loops that LLVM vectorises,
//! with a polynomial exp (libm's scalar `expf` was most of the cell's time). On x86-64 the same
//! code is also compiled for AVX2 and AVX-512 and picked at run time; no FMA contraction happens in either
//! version, so all versions give bit-identical results.

const LOG2E: f32 = std::f32::consts::LOG2_E;

/// exp(x) to ~1 ulp in the normal range (Cephes' expf polynomial after range reduction).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.3, 88.3);
    // Round to nearest by adding 1.5·2^23: the sum's low mantissa bits then hold k as an
    // integer, so no float-to-int conversion is needed (Rust's saturating `as` does not vectorise).
    let y = x * LOG2E + 12_582_912.0;
    let k = y - 12_582_912.0;
    let r = x - k * 0.693_359_4 - k * -2.121_944_4e-4;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let e = p * r * r + r + 1.0;
    // k ∈ [-126, 128): 2^k built from its exponent bits, in two factors so that k = 128 works
    let ki = (y.to_bits() as i32).wrapping_sub(0x4B40_0000);
    let half = ki >> 1;
    let s1 = f32::from_bits((half.wrapping_add(127) as u32) << 23);
    let s2 = f32::from_bits((ki.wrapping_sub(half).wrapping_add(127) as u32) << 23);
    e * s1 * s2
}

#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

/// One LSTM cell for `rows` rows: `g` holds pre-activations (i, f, g, o per row), less `bias`
/// when one is given (added here, while the row is in registers, instead of in a pass of its
/// own), and is overwritten by the activations; writes `c`, `h` and `tanh(c)`.
#[inline(always)]
fn cell_forward_impl(g: &mut [f32], bias: Option<&[f32]>, c_prev: &[f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hd: usize) {
    for (((g, cp), (c, h)), tc) in g.chunks_exact_mut(4 * hd).zip(c_prev.chunks_exact(hd)).zip(c.chunks_exact_mut(hd).zip(h.chunks_exact_mut(hd))).zip(tc.chunks_exact_mut(hd)) {
        if let Some(b) = bias {
            g.iter_mut().zip(b).for_each(|(v, b)| *v += b);
        }
        let (ifg, o) = g.split_at_mut(3 * hd);
        let (if_, gg) = ifg.split_at_mut(2 * hd);
        if_.iter_mut().for_each(|v| *v = sigmoid(*v));
        o.iter_mut().for_each(|v| *v = sigmoid(*v));
        gg.iter_mut().for_each(|v| *v = tanh(*v));
        let (i, f) = if_.split_at(hd);
        for j in 0..hd {
            c[j] = f[j] * cp[j] + i[j] * gg[j];
        }
        for j in 0..hd {
            tc[j] = tanh(c[j]);
        }
        for j in 0..hd {
            h[j] = o[j] * tc[j];
        }
    }
}

/// Backward of `cell_forward` for `rows` rows: from dL/dh = `d_out` (the layer's output
/// gradient) + `dh_next` (the recurrent term) and the incoming dL/dc (`dc`, replaced by
/// dL/dc_prev), writes dL/d(pre-activation) to `dg` and adds each row of it to `bias_sum`
/// (`4·hd`, the bias gradient) while the row is in registers.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cell_backward_impl(a: &[f32], c_prev: &[f32], tc: &[f32], d_out: &[f32], dh_next: &[f32], dc: &mut [f32], dg: &mut [f32], bias_sum: &mut [f32], hd: usize) {
    let rows = a.chunks_exact(4 * hd).zip(c_prev.chunks_exact(hd)).zip(tc.chunks_exact(hd));
    let grads = d_out.chunks_exact(hd).zip(dh_next.chunks_exact(hd)).zip(dc.chunks_exact_mut(hd)).zip(dg.chunks_exact_mut(4 * hd));
    for (((a, cp), tc), (((d_out, dh_next), dc), dg)) in rows.zip(grads) {
        let (i, rest) = a.split_at(hd);
        let (f, rest) = rest.split_at(hd);
        let (gg, o) = rest.split_at(hd);
        let (di, rest) = dg.split_at_mut(hd);
        let (df, rest) = rest.split_at_mut(hd);
        let (dgg, do_) = rest.split_at_mut(hd);
        for j in 0..hd {
            let dh = d_out[j] + dh_next[j];
            let dcj = dh * o[j] * (1.0 - tc[j] * tc[j]) + dc[j];
            di[j] = dcj * gg[j] * i[j] * (1.0 - i[j]);
            df[j] = dcj * cp[j] * f[j] * (1.0 - f[j]);
            dgg[j] = dcj * i[j] * (1.0 - gg[j] * gg[j]);
            do_[j] = dh * tc[j] * o[j] * (1.0 - o[j]);
            dc[j] = dcj * f[j];
        }
        bias_sum.iter_mut().zip(dg.iter()).for_each(|(s, d)| *s += d);
    }
}

/// Adds every `sum.len()`-wide row of `m` to `sum` (the bias gradient of a Linear layer).
#[inline(always)]
fn add_rows_impl(sum: &mut [f32], m: &[f32]) {
    for row in m.chunks_exact(sum.len()) {
        sum.iter_mut().zip(row).for_each(|(s, v)| *s += v);
    }
}

/// ELU's backward in place: `d *= ELU'(z)` where `a = ELU(z)`; ELU'(z) = 1 for z > 0, else
/// exp(z) = a + 1.
#[inline(always)]
fn elu_backward_impl(d: &mut [f32], a: &[f32]) {
    d.iter_mut().zip(a).for_each(|(d, &a)| *d = if a <= 0.0 { *d * (a + 1.0) } else { *d });
}

#[inline(always)]
fn elu_impl(v: &mut [f32]) {
    // exp(x) − 1 instead of exp_m1: loses relative precision only where |x| < 1e-3, where the
    // absolute error (~1e-7) is what matters for a hidden activation.
    v.iter_mut().for_each(|x| *x = if *x > 0.0 { *x } else { exp(*x) - 1.0 });
}

/// The same function compiled for AVX2 and for AVX-512 beside the baseline, picked at run
/// time (`simd_level`); the bodies are the `_impl` functions, so every version computes alike.
macro_rules! dispatched {
    ($(#[$doc:meta])* pub fn $name:ident($($arg:ident: $ty:ty),*) = $imp:ident, $avx2:ident, $avx512:ident;) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx2($($arg: $ty),*) {
            $imp($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx512($($arg: $ty),*) {
            $imp($($arg),*)
        }
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            match simd_level() {
                // SAFETY: the CPU supports the feature (checked at run time).
                2 => return unsafe { $avx512($($arg),*) },
                1 => return unsafe { $avx2($($arg),*) },
                _ => {}
            }
            $imp($($arg),*)
        }
    };
}

dispatched! {
    pub fn cell_forward(g: &mut [f32], bias: Option<&[f32]>, c_prev: &[f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hd: usize) = cell_forward_impl, cell_forward_avx2, cell_forward_avx512;
}
dispatched! {
    pub fn cell_backward(a: &[f32], c_prev: &[f32], tc: &[f32], d_out: &[f32], dh_next: &[f32], dc: &mut [f32], dg: &mut [f32], bias_sum: &mut [f32], hd: usize) = cell_backward_impl, cell_backward_avx2, cell_backward_avx512;
}
dispatched! {
    /// ELU (α = 1) in place.
    pub fn elu_inplace(v: &mut [f32]) = elu_impl, elu_avx2, elu_avx512;
}
dispatched! {
    /// `sum += row` for every `sum.len()`-wide row of `m`.
    pub fn add_rows(sum: &mut [f32], m: &[f32]) = add_rows_impl, add_rows_avx2, add_rows_avx512;
}
dispatched! {
    /// `d *= ELU'(z)` given `a = ELU(z)`.
    pub fn elu_backward(d: &mut [f32], a: &[f32]) = elu_backward_impl, elu_backward_avx2, elu_backward_avx512;
}

/// 2 = AVX-512F, 1 = AVX2, 0 = baseline.
#[cfg(target_arch = "x86_64")]
fn simd_level() -> u8 {
    use std::sync::OnceLock;
    static LEVEL: OnceLock<u8> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        if std::arch::is_x86_feature_detected!("avx512f") {
            2
        } else if std::arch::is_x86_feature_detected!("avx2") {
            1
        } else {
            0
        }
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_exp_sigmoid_tanh_are_accurate() {
        let mut worst = [0.0f64; 3];
        for k in -20000..=20000 {
            let x = k as f32 * 4.35e-3; // ±87, inside the clamp
            let e = super::exp(x) as f64;
            let want = (x as f64).exp();
            worst[0] = worst[0].max(((e - want) / want).abs());
            worst[1] = worst[1].max((super::sigmoid(x) as f64 - 1.0 / (1.0 + (-x as f64).exp())).abs());
            worst[2] = worst[2].max((super::tanh(x) as f64 - (x as f64).tanh()).abs());
        }
        assert!(worst[0] < 5e-7 && worst[1] < 2e-7 && worst[2] < 3e-7, "{worst:?}");
        assert!(super::sigmoid(-200.0) >= 0.0 && super::tanh(200.0) == 1.0 && super::tanh(-200.0) == -1.0);
    }
}

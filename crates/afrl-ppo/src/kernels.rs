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

/// Backward of `cell_forward` for `rows` rows: from dL/dh (`dh`, already including the
/// recurrent term) and the incoming dL/dc (`dc`, replaced by dL/dc_prev), writes dL/d(pre-activation) to `dg`.
#[inline(always)]
fn cell_backward_impl(a: &[f32], c_prev: &[f32], tc: &[f32], dh: &[f32], dc: &mut [f32], dg: &mut [f32], hd: usize) {
    for ((((a, cp), tc), (dh, dc)), dg) in a.chunks_exact(4 * hd).zip(c_prev.chunks_exact(hd)).zip(tc.chunks_exact(hd)).zip(dh.chunks_exact(hd).zip(dc.chunks_exact_mut(hd))).zip(dg.chunks_exact_mut(4 * hd)) {
        let (i, rest) = a.split_at(hd);
        let (f, rest) = rest.split_at(hd);
        let (gg, o) = rest.split_at(hd);
        let (di, rest) = dg.split_at_mut(hd);
        let (df, rest) = rest.split_at_mut(hd);
        let (dgg, do_) = rest.split_at_mut(hd);
        for j in 0..hd {
            let dcj = dh[j] * o[j] * (1.0 - tc[j] * tc[j]) + dc[j];
            di[j] = dcj * gg[j] * i[j] * (1.0 - i[j]);
            df[j] = dcj * cp[j] * f[j] * (1.0 - f[j]);
            dgg[j] = dcj * i[j] * (1.0 - gg[j] * gg[j]);
            do_[j] = dh[j] * tc[j] * o[j] * (1.0 - o[j]);
            dc[j] = dcj * f[j];
        }
    }
}

#[inline(always)]
fn elu_impl(v: &mut [f32]) {
    // exp(x) − 1 instead of exp_m1: loses relative precision only where |x| < 1e-3, where the
    // absolute error (~1e-7) is what matters for a hidden activation.
    v.iter_mut().for_each(|x| *x = if *x > 0.0 { *x } else { exp(*x) - 1.0 });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn elu_avx512(v: &mut [f32]) {
    elu_impl(v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn elu_avx2(v: &mut [f32]) {
    elu_impl(v)
}

/// ELU (α = 1) in place.
pub fn elu_inplace(v: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the feature (checked at run time).
        2 => return unsafe { elu_avx512(v) },
        1 => return unsafe { elu_avx2(v) },
        _ => {}
    }
    elu_impl(v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cell_forward_avx2(g: &mut [f32], bias: Option<&[f32]>, c_prev: &[f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hd: usize) {
    cell_forward_impl(g, bias, c_prev, c, h, tc, hd)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cell_backward_avx2(a: &[f32], c_prev: &[f32], tc: &[f32], dh: &[f32], dc: &mut [f32], dg: &mut [f32], hd: usize) {
    cell_backward_impl(a, c_prev, tc, dh, dc, dg, hd)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn cell_forward_avx512(g: &mut [f32], bias: Option<&[f32]>, c_prev: &[f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hd: usize) {
    cell_forward_impl(g, bias, c_prev, c, h, tc, hd)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn cell_backward_avx512(a: &[f32], c_prev: &[f32], tc: &[f32], dh: &[f32], dc: &mut [f32], dg: &mut [f32], hd: usize) {
    cell_backward_impl(a, c_prev, tc, dh, dc, dg, hd)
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

pub fn cell_forward(g: &mut [f32], bias: Option<&[f32]>, c_prev: &[f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hd: usize) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the feature (checked at run time).
        2 => return unsafe { cell_forward_avx512(g, bias, c_prev, c, h, tc, hd) },
        1 => return unsafe { cell_forward_avx2(g, bias, c_prev, c, h, tc, hd) },
        _ => {}
    }
    cell_forward_impl(g, bias, c_prev, c, h, tc, hd)
}

pub fn cell_backward(a: &[f32], c_prev: &[f32], tc: &[f32], dh: &[f32], dc: &mut [f32], dg: &mut [f32], hd: usize) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the feature (checked at run time).
        2 => return unsafe { cell_backward_avx512(a, c_prev, tc, dh, dc, dg, hd) },
        1 => return unsafe { cell_backward_avx2(a, c_prev, tc, dh, dc, dg, hd) },
        _ => {}
    }
    cell_backward_impl(a, c_prev, tc, dh, dc, dg, hd)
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

//! Row-major matrix products on top of the `gemm` crate (the kernel burn-flex itself uses).

/// `dst[m×n] (+)= op(a)[m×k] · op(b)[k×n]`, all row-major; `ta`/`tb` read `a` as `[k×m]` /
/// `b` as `[n×k]` (i.e. multiply by the transpose without copying).
#[allow(clippy::too_many_arguments)]
pub fn matmul(dst: &mut [f32], a: &[f32], b: &[f32], m: usize, k: usize, n: usize, ta: bool, tb: bool, accumulate: bool) {
    assert!(dst.len() >= m * n && a.len() >= m * k && b.len() >= k * n, "matmul: buffer too small");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return;
    }
    let (a_rs, a_cs) = if ta { (1, m as isize) } else { (k as isize, 1) };
    let (b_rs, b_cs) = if tb { (1, k as isize) } else { (n as isize, 1) };
    // Small products lose more to thread hand-off than they gain.
    let par = if m * n * k >= 1 << 18 { gemm::Parallelism::Rayon(0) } else { gemm::Parallelism::None };
    // SAFETY: the asserts above bound every index the strides can reach.
    unsafe {
        gemm::gemm(
            m, n, k,
            dst.as_mut_ptr(), 1, n as isize, accumulate,
            a.as_ptr(), a_cs, a_rs,
            b.as_ptr(), b_cs, b_rs,
            1.0, 1.0, false, false, false, par,
        );
    }
}

/// `matmul` in the given arithmetic (`MatmulPrecision`).
#[allow(clippy::too_many_arguments)]
pub fn product(prec: MatmulPrecision, dst: &mut [f32], a: &[f32], b: &[f32], m: usize, k: usize, n: usize, ta: bool, tb: bool, accumulate: bool) {
    match prec {
        MatmulPrecision::Bf16 => crate::bf16::matmul_bf16(dst, a, b, m, k, n, ta, tb, accumulate),
        _ => matmul(dst, a, b, m, k, n, ta, tb, accumulate),
    }
}

/// A weight matrix `op(b)` (`[k×n]`, or `b` as `[n×k]` with `tb`) that is the right operand of
/// many products (every step of an LSTM), prepared once for the arithmetic.
pub enum Weight<'a> {
    F32 { b: &'a [f32], k: usize, n: usize, tb: bool },
    /// bf16 without AMX: a rounded copy for the f32 kernel.
    Rounded { b: Vec<f32>, k: usize, n: usize, tb: bool },
    Tiles(crate::bf16::RightOperand),
}

impl<'a> Weight<'a> {
    pub fn new(prec: MatmulPrecision, b: &'a [f32], k: usize, n: usize, tb: bool) -> Self {
        match prec {
            MatmulPrecision::Bf16 if crate::bf16::amx_available() => Weight::Tiles(crate::bf16::RightOperand::pack(b, k, n, tb)),
            MatmulPrecision::Bf16 => Weight::Rounded { b: crate::bf16::rounded(&b[..k * n]), k, n, tb },
            _ => Weight::F32 { b, k, n, tb },
        }
    }

    /// `dst[m×n] (+)= a[m×k] · op(b)`.
    pub fn mul(&self, dst: &mut [f32], a: &[f32], m: usize, accumulate: bool) {
        match self {
            Weight::F32 { b, k, n, tb } => matmul(dst, a, b, m, *k, *n, false, *tb, accumulate),
            Weight::Rounded { b, k, n, tb } => {
                let ra = crate::bf16::rounded(&a[..m * k]);
                matmul(dst, &ra, b, m, *k, *n, false, *tb, accumulate);
                give(ra);
            }
            Weight::Tiles(t) => t.mul(dst, a, m, false, accumulate),
        }
    }
}

impl Drop for Weight<'_> {
    fn drop(&mut self) {
        if let Weight::Rounded { b, .. } = self {
            give(std::mem::take(b));
        }
    }
}

/// `dst[m×n] += aᵀ·b` for row-major `a: [rows×m]`, `b: [rows×n]` (weight gradients), computed
/// as `(bᵀ·a)ᵀ`: with the long reduction over `rows`, gemm streams a row-major right operand
/// much faster than a transposed left one (~1.5× here).
pub fn add_at_b(prec: MatmulPrecision, dst: &mut [f32], a: &[f32], b: &[f32], rows: usize, m: usize, n: usize) {
    let mut t = take(n * m);
    product(prec, &mut t, b, a, n, rows, m, true, false, false);
    for r in 0..m {
        for c in 0..n {
            dst[r * n + c] += t[c * m + r];
        }
    }
    give(t);
}

/// `[a | b]`: rows of `a` (`a_w` wide) and `b` (`b_w` wide) side by side, `a_w + b_w` wide, in a
/// pooled buffer (`give` it back).
pub fn concat_columns(a: &[f32], a_w: usize, b: &[f32], b_w: usize) -> Vec<f32> {
    use rayon::prelude::*;
    let rows = a.len() / a_w;
    assert_eq!(b.len(), rows * b_w, "concat_columns: {} rows of {a_w} against {} floats of {b_w}-wide rows", rows, b.len());
    let w = a_w + b_w;
    let mut out = take(rows * w);
    out.par_chunks_mut(w * 256).zip(a.par_chunks(a_w * 256).zip(b.par_chunks(b_w * 256))).for_each(|(d, (a, b))| {
        for ((d, a), b) in d.chunks_exact_mut(w).zip(a.chunks_exact(a_w)).zip(b.chunks_exact(b_w)) {
            d[..a_w].copy_from_slice(a);
            d[a_w..].copy_from_slice(b);
        }
    });
    out
}

use std::sync::Mutex;

use crate::config::MatmulPrecision;

/// Recycled large buffers of one element type. A PPO update allocates the same ~100 MB of
/// activations for every mini-batch; fresh allocations come back as new pages from the kernel,
/// and the page faults cost more than the arithmetic.
pub struct Pool<T> {
    buffers: Mutex<Vec<Vec<T>>>,
    /// Smaller buffers are dropped instead of kept.
    min_capacity: usize,
    max_buffers: usize,
}

impl<T: Copy + Default> Pool<T> {
    pub const fn new(min_capacity: usize, max_buffers: usize) -> Self {
        Self { buffers: Mutex::new(Vec::new()), min_capacity, max_buffers }
    }

    /// A buffer of `len` elements whose contents are unspecified (callers overwrite it fully):
    /// the smallest pooled one that fits, or a new one.
    pub fn take(&self, len: usize) -> Vec<T> {
        let mut pool = self.buffers.lock().unwrap_or_else(|e| e.into_inner());
        let best = pool.iter().enumerate().filter(|(_, v)| v.capacity() >= len).min_by_key(|(_, v)| v.capacity()).map(|(i, _)| i);
        let mut v = match best {
            Some(i) => pool.swap_remove(i),
            None => Vec::with_capacity(len),
        };
        drop(pool);
        v.truncate(len);
        v.resize(len, T::default());
        v
    }

    /// Returns a buffer to the pool.
    pub fn give(&self, v: Vec<T>) {
        if v.capacity() < self.min_capacity {
            return;
        }
        let mut pool = self.buffers.lock().unwrap_or_else(|e| e.into_inner());
        if pool.len() < self.max_buffers {
            pool.push(v);
        }
    }
}

static POOL: Pool<f32> = Pool::new(4096, 64);

/// A pooled buffer of `len` floats whose contents are unspecified (callers overwrite it fully).
pub fn take(len: usize) -> Vec<f32> {
    POOL.take(len)
}

pub fn take_zeroed(len: usize) -> Vec<f32> {
    let mut v = take(len);
    v.fill(0.0);
    v
}

/// Returns a buffer to the pool.
pub fn give(v: Vec<f32>) {
    POOL.give(v)
}

/// Runs `a` and `b` at the same time, each on its own half of the threads. The actor and the
/// critic are independent and each has a long chain of small sequential steps; two chains side
/// by side keep both cores busy without synchronising at every step.
pub fn join_halves<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    use std::sync::{Arc, OnceLock};
    type Pools = Arc<[rayon::ThreadPool; 2]>;
    static PAIR: OnceLock<Mutex<Option<(usize, Pools)>>> = OnceLock::new();
    let n = rayon::current_num_threads();
    if n < 2 {
        return (a(), b());
    }
    let pools = {
        let mut slot = PAIR.get_or_init(|| Mutex::new(None)).lock().unwrap_or_else(|e| e.into_inner());
        match &*slot {
            Some((m, p)) if *m == n => p.clone(),
            _ => {
                let make = |k| rayon::ThreadPoolBuilder::new().num_threads(k).build().expect("thread pool");
                let p: Pools = Arc::new([make(n / 2), make(n - n / 2)]);
                *slot = Some((n, p.clone()));
                p
            }
        }
    };
    rayon::join(|| pools[0].install(a), || pools[1].install(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The LSTM's weight gradients as one product over `concat_columns(x, h)` (what
    /// `lstm::backward` does) equal the two separate products.
    #[test]
    fn merged_weight_gradients_equal_separate_products() {
        let r = |n: usize, k: usize| (0..n).map(|i| ((i * 7919 + k) % 1000) as f32 * 1e-3 - 0.5).collect::<Vec<f32>>();
        let (rows, inp, hd, g4) = (3000usize, 47usize, 64usize, 256usize);
        let (dg, x, h) = (r(rows * g4, 1), r(rows * inp, 2), r(rows * hd, 3));
        let (mut gih, mut ghh) = (vec![0.0f32; g4 * inp], vec![0.0f32; g4 * hd]);
        add_at_b(MatmulPrecision::F32, &mut gih, &dg, &x, rows, g4, inp);
        add_at_b(MatmulPrecision::F32, &mut ghh, &dg, &h, rows, g4, hd);
        let w = inp + hd;
        let xh = concat_columns(&x, inp, &h, hd);
        let mut merged = vec![0.0f32; g4 * w];
        add_at_b(MatmulPrecision::F32, &mut merged, &dg, &xh, rows, g4, w);
        for rr in 0..g4 {
            for c in 0..w {
                let sep = if c < inp { gih[rr * inp + c] } else { ghh[rr * hd + c - inp] };
                let m = merged[rr * w + c];
                assert!((m - sep).abs() <= 1e-4 * (1.0 + sep.abs()), "row {rr} col {c}: merged {m} separate {sep}");
            }
        }
    }
}

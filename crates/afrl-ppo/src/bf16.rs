//! Matrix products with bf16 inputs and f32 accumulation, for the gradients of the PPO update
//! (`ppo.backward_precision = "bf16"`, `docs/learner.md`).
//!
//! On CPUs with Intel AMX (Sapphire Rapids and later) the product runs on the tile unit, whose
//! bf16 multiply-accumulate rate is many times the AVX-512 f32 rate; the inputs are rounded to
//! bf16 (round to nearest even), every product of two bf16 numbers is exact in f32, and the sums
//! are f32. Elsewhere the same rounding is applied to copies of the inputs and the product runs on
//! the f32 kernel, so a config means the same arithmetic precision on every machine. What
//! differs: the order of the f32 sums (as always between kernels), and the tiles flush denormals
//! (below 1.2e-38) to zero.
//!
//! Layouts. AMX multiplies a tile of 16 rows × 32 bf16 of the left operand by a tile of the right
//! operand in "VNNI" order (16 rows of 16 column-pairs: row `p` holds `k = 2p, 2p + 1` of every
//! column side by side) into a 16 × 16 f32 tile. Both operands are packed into whole tiles,
//! padded with zeros to 32 rows/columns (a 2 × 2 block of output tiles per kernel call) and to
//! multiples of 32 along the sum.

use std::sync::OnceLock;

use rayon::prelude::*;

use crate::linalg::{give, matmul, take, Pool};

/// Tile rows.
const TR: usize = 16;
/// bf16 per tile row (64 bytes).
const TK: usize = 32;
/// Elements of one tile.
const TILE: usize = TR * TK;
/// Output rows and columns of one kernel call (2 × 2 tiles).
const BLOCK: usize = 32;

/// Whether this process can run AMX bf16 tiles: the CPU has AMX-TILE and AMX-BF16 and the kernel
/// granted the tile data state (Linux asks every process to request it). `AFRL_NO_AMX=1` in the
/// environment says no, as oneDNN's `ONEDNN_MAX_CPU_ISA` does, to run the rounded fallback on
/// a machine that has AMX.
pub fn amx_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| !std::env::var("AFRL_NO_AMX").is_ok_and(|v| !v.is_empty() && v != "0") && detect())
}

#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn detect() -> bool {
    if std::arch::x86_64::__cpuid(0).eax < 7 {
        return false;
    }
    let leaf7 = std::arch::x86_64::__cpuid_count(7, 0);
    let (amx_bf16, amx_tile) = (leaf7.edx >> 22 & 1 == 1, leaf7.edx >> 24 & 1 == 1);
    if !(amx_bf16 && amx_tile && is_x86_feature_detected!("avx512bw") && is_x86_feature_detected!("avx512bf16")) {
        return false;
    }
    const SYS_ARCH_PRCTL: i64 = 158;
    const ARCH_REQ_XCOMP_PERM: i64 = 0x1023;
    const XFEATURE_XTILEDATA: i64 = 18;
    let ret: i64;
    // SAFETY: arch_prctl(ARCH_REQ_XCOMP_PERM, XTILEDATA) only changes which extended states this
    // process may use; it fails cleanly (negative errno) where the kernel does not allow it.
    unsafe {
        std::arch::asm!("syscall", inlateout("rax") SYS_ARCH_PRCTL => ret, in("rdi") ARCH_REQ_XCOMP_PERM, in("rsi") XFEATURE_XTILEDATA,
            lateout("rcx") _, lateout("r11") _, options(nostack));
    }
    ret == 0
}

#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
fn detect() -> bool {
    false
}

/// The bits of `x` rounded to the nearest bf16 (ties to even), in the upper half; NaN stays NaN.
#[inline(always)]
fn round_bits(x: f32) -> u32 {
    let b = x.to_bits();
    let r = b.wrapping_add(0x7fff + ((b >> 16) & 1));
    if b & 0x7fff_ffff > 0x7f80_0000 { 0x7fc0_0000 } else { r & 0xffff_0000 }
}

/// `x` rounded to the nearest bf16, as an f32.
#[inline(always)]
pub fn round_to_bf16(x: f32) -> f32 {
    f32::from_bits(round_bits(x))
}

fn pad(x: usize, to: usize) -> usize {
    x.div_ceil(to) * to
}

/// `dst[m×n] (+)= op(a)[m×k] · op(b)[k×n]` with bf16 inputs; arguments as `linalg::matmul`.
#[allow(clippy::too_many_arguments)]
pub fn matmul_bf16(dst: &mut [f32], a: &[f32], b: &[f32], m: usize, k: usize, n: usize, ta: bool, tb: bool, accumulate: bool) {
    assert!(dst.len() >= m * n && a.len() >= m * k && b.len() >= k * n, "matmul_bf16: buffer too small");
    if m == 0 || n == 0 || k == 0 || !amx_available() {
        return matmul_rounded(dst, a, b, m, k, n, ta, tb, accumulate);
    }
    let right = RightOperand::pack(b, k, n, tb);
    right.mul(dst, a, m, ta, accumulate);
}

/// A right operand packed once for several products (a weight matrix used at every step).
pub struct RightOperand {
    words: Vec<u32>,
    k: usize,
    n: usize,
}

impl RightOperand {
    /// `op(b)` (`[k×n]`, or `b` as `[n×k]` with `tb`) in VNNI tiles. Only where `amx_available`.
    pub fn pack(b: &[f32], k: usize, n: usize, tb: bool) -> Self {
        assert!(b.len() >= k * n, "RightOperand: buffer too small");
        assert!(k > 0 && n > 0, "RightOperand: an empty {k} × {n} operand");
        // The packers' AVX-512 BF16 instructions exist wherever AMX does.
        assert!(amx_available(), "AMX tiles used on a CPU or kernel without them");
        Self { words: pack_right(b, k, n, tb), k, n }
    }

    /// `dst[m×n] (+)= op(a)[m×k] · self`, on AMX tiles.
    pub fn mul(&self, dst: &mut [f32], a: &[f32], m: usize, ta: bool, accumulate: bool) {
        let (k, n) = (self.k, self.n);
        assert!(dst.len() >= m * n && a.len() >= m * k, "RightOperand::mul: buffer too small");
        assert!(amx_available(), "AMX tiles used on a CPU or kernel without them");
        if m == 0 || n == 0 {
            return;
        }
        let (kb, mtiles, ntiles) = (pad(k, TK) / TK, pad(m, BLOCK) / TR, pad(n, BLOCK) / TR);
        let (mp, np) = (mtiles * TR, ntiles * TR);
        let left = pack_left(a, m, k, ta);
        // Output tiles go straight to `dst` when its shape is whole blocks, else through a
        // padded copy.
        let aligned = mp == m && np == n;
        let mut padded = if aligned { Vec::new() } else { take(mp * np) };
        if !aligned && accumulate {
            for (p, d) in padded.chunks_exact_mut(np).zip(dst.chunks_exact(n)).take(m) {
                p[..n].copy_from_slice(d);
            }
        }
        let (c, ldc) = if aligned { (Shared(dst.as_mut_ptr()), n) } else { (Shared(padded.as_mut_ptr()), np) };
        // Blocks in the order that reuses the larger operand's tiles in the inner loop.
        let (mbs, nbs) = (mp / BLOCK, np / BLOCK);
        let blocks: Vec<(usize, usize)> =
            if m >= n { (0..mbs).flat_map(|i| (0..nbs).map(move |j| (i, j))).collect() } else { (0..nbs).flat_map(|j| (0..mbs).map(move |i| (i, j))).collect() };
        let (pa, pb) = (Shared(left.as_ptr() as *mut u32), Shared(self.words.as_ptr() as *mut u32));
        let run = |group: &[(usize, usize)]| {
            let mut cfg = TileConfig::new();
            // SAFETY: amx_available() said the tile state is granted; both packs hold whole tiles
            // for every block and slice addressed; each block of `c` belongs to one group.
            unsafe {
                cfg.load();
                // The sum in slices of KC tiles, so that one slice of both operands stays in cache.
                for t0 in (0..kb).step_by(KC) {
                    let t1 = (t0 + KC).min(kb);
                    for &(i, j) in group {
                        let at = |t: usize, tiles: usize, x: usize| (t * tiles + 2 * x) * TILE_WORDS;
                        block(
                            pa.get().add(at(t0, mtiles, i)),
                            mtiles * TILE_WORDS,
                            pb.get().add(at(t0, ntiles, j)),
                            ntiles * TILE_WORDS,
                            t1 - t0,
                            c.get().add(i * BLOCK * ldc + j * BLOCK),
                            ldc,
                            accumulate || t0 > 0,
                        );
                    }
                }
                release();
            }
        };
        let groups = if m * n * k >= 1 << 20 && rayon::current_num_threads() > 1 { 4 * rayon::current_num_threads() } else { 1 };
        let size = blocks.len().div_ceil(groups);
        if groups > 1 {
            blocks.par_chunks(size).for_each(run);
        } else {
            run(&blocks);
        }
        if !aligned {
            for (d, p) in dst.chunks_exact_mut(n).zip(padded.chunks_exact(np)).take(m) {
                d.copy_from_slice(&p[..n]);
            }
            give(padded);
        }
        WORDS.give(left);
    }
}

/// Slices of the sum per pass over the blocks (32 × 16 = 512 terms: 16 KB of left tiles for
/// a block row, and as much right).
const KC: usize = 16;

/// A buffer's base pointer, shared by tasks that write disjoint parts of it (output blocks,
/// packed tiles).
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
// SAFETY: every task writes parts no other task writes (see `RightOperand::mul` and the packers).
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

impl<T> Shared<T> {
    // A method, so that closures capture the wrapper and not its raw field.
    fn get(self) -> *mut T {
        self.0
    }
}

impl Drop for RightOperand {
    fn drop(&mut self) {
        WORDS.give(std::mem::take(&mut self.words));
    }
}

/// The same product on the f32 kernel after rounding both inputs to bf16: the fallback without
/// AMX, and the reference the AMX path is tested against.
#[allow(clippy::too_many_arguments)]
pub fn matmul_rounded(dst: &mut [f32], a: &[f32], b: &[f32], m: usize, k: usize, n: usize, ta: bool, tb: bool, accumulate: bool) {
    let (ra, rb) = (rounded(&a[..m * k]), rounded(&b[..k * n]));
    matmul(dst, &ra, &rb, m, k, n, ta, tb, accumulate);
    give(ra);
    give(rb);
}

/// A pooled copy of `v` rounded to bf16 values.
pub fn rounded(v: &[f32]) -> Vec<f32> {
    let mut r = take(v.len());
    r.par_chunks_mut(1 << 14).zip(v.par_chunks(1 << 14)).for_each(|(r, v)| r.iter_mut().zip(v).for_each(|(r, v)| *r = round_to_bf16(*v)));
    r
}

/// Two bf16 in one word, `lo` in the low half (the earlier index along the sum).
#[inline(always)]
fn word(lo: f32, hi: f32) -> u32 {
    round_bits(hi) | (round_bits(lo) >> 16)
}

/// Words (bf16 pairs) per tile: 16 rows of 16.
const TILE_WORDS: usize = TILE / 2;
/// Words per tile row.
const ROW_WORDS: usize = TK / 2;

/// Packing work below this many floats runs on the calling thread (waking rayon's workers costs
/// more than it saves).
const PAR_PACK: usize = 1 << 16;

impl Shared<u32> {
    /// SAFETY: `at` plus one tile lies inside the buffer, and no other task writes that tile.
    unsafe fn tile<'t>(self, at: usize) -> &'t mut [u32] {
        std::slice::from_raw_parts_mut(self.0.add(at), TILE_WORDS)
    }
}

/// Runs `f(i)` for `i < count`, in parallel when the work (`floats`) is worth it.
fn for_each_index(count: usize, floats: usize, f: impl Fn(usize) + Sync + Send) {
    if floats >= PAR_PACK && rayon::current_num_threads() > 1 {
        (0..count).into_par_iter().for_each(f);
    } else {
        (0..count).for_each(f);
    }
}

/// The left operand as tiles `[k/32][m/16][16 rows][16 pairs]` (the tiles of one 32-wide slice
/// of the sum side by side), rows padded to 32, zeros in the padding.
fn pack_left(a: &[f32], m: usize, k: usize, ta: bool) -> Vec<u32> {
    let (mtiles, kb) = (pad(m, BLOCK) / TR, pad(k, TK) / TK);
    let mut out = WORDS.take(kb * mtiles * TILE_WORDS);
    let words = Shared(out.as_mut_ptr());
    let at = |kk: usize, r: usize| if kk < k && r < m { if ta { a[kk * m + r] } else { a[r * k + kk] } } else { 0.0 };
    if !ta {
        // Row-tile by row-tile, reading each source row once.
        for_each_index(mtiles, m * k, |mt| {
            let rows = (m.saturating_sub(mt * TR)).min(TR);
            for kt in 0..kb {
                // SAFETY: tile (kt, mt) is written by this task only.
                let tile = unsafe { words.tile((kt * mtiles + mt) * TILE_WORDS) };
                let k0 = kt * TK;
                for (r, dst) in tile.chunks_exact_mut(ROW_WORDS).enumerate() {
                    if r >= rows {
                        dst.fill(0);
                        continue;
                    }
                    let src = &a[(mt * TR + r) * k..(mt * TR + r + 1) * k];
                    let mut tail = [0.0f32; TK];
                    let s = if k0 + TK <= k {
                        &src[k0..k0 + TK]
                    } else {
                        tail[..k - k0].copy_from_slice(&src[k0..]);
                        &tail[..]
                    };
                    // SAFETY: 32 floats in `s`; the tile row holds 16 words.
                    unsafe { simd::words_of_32(s.as_ptr(), dst.as_mut_ptr()) };
                }
            }
        });
    } else {
        // `a` is `[k × m]`: slice by slice of 32 source rows, which lie side by side.
        for_each_index(kb, m * k, |kt| {
            let k0 = kt * TK;
            for mt in 0..mtiles {
                // SAFETY: tile (kt, mt) is written by this task only.
                let tile = unsafe { words.tile((kt * mtiles + mt) * TILE_WORDS) };
                if k0 + TK <= k && (mt + 1) * TR <= m {
                    // SAFETY: rows k0..k0 + 32 of `a` exist and hold 16 values from mt · 16.
                    unsafe { simd::transposed_tile(a[k0 * m + mt * TR..].as_ptr(), m, tile.as_mut_ptr()) };
                    continue;
                }
                for (r, dst) in tile.chunks_exact_mut(ROW_WORDS).enumerate() {
                    for (j, d) in dst.iter_mut().enumerate() {
                        *d = word(at(k0 + 2 * j, mt * TR + r), at(k0 + 2 * j + 1, mt * TR + r));
                    }
                }
            }
        });
    }
    out
}

/// The right operand as VNNI tiles `[k/32][n/16][16 pairs][16 columns]` (a word holds rows
/// `2p` and `2p + 1` of one column), columns padded to 32, zeros in the padding.
fn pack_right(b: &[f32], k: usize, n: usize, tb: bool) -> Vec<u32> {
    let (ntiles, kb) = (pad(n, BLOCK) / TR, pad(k, TK) / TK);
    let mut out = WORDS.take(kb * ntiles * TILE_WORDS);
    let words = Shared(out.as_mut_ptr());
    // op(b) at (row kk, column c)
    let at = |kk: usize, c: usize| if kk < k && c < n { if tb { b[c * k + kk] } else { b[kk * n + c] } } else { 0.0 };
    // Slice by slice of 32 rows of op(b): for `b` as `[k × n]` they lie side by side.
    for_each_index(kb, k * n, |kt| {
        for nt in 0..ntiles {
            // SAFETY: tile (kt, nt) is written by this task only.
            let tile = unsafe { words.tile((kt * ntiles + nt) * TILE_WORDS) };
            for (p, dst) in tile.chunks_exact_mut(ROW_WORDS).enumerate() {
                let kk = kt * TK + 2 * p;
                if !tb && kk + 1 < k && (nt + 1) * TR <= n {
                    let (s0, s1) = (&b[kk * n + nt * TR..][..TR], &b[(kk + 1) * n + nt * TR..][..TR]);
                    // SAFETY: 16 floats in each source row, 16 words in the tile row.
                    unsafe { simd::store_pair_words(s0.as_ptr(), s1.as_ptr(), dst.as_mut_ptr()) };
                } else {
                    for (c, d) in dst.iter_mut().enumerate() {
                        *d = word(at(kk, nt * TR + c), at(kk + 1, nt * TR + c));
                    }
                }
            }
        }
    });
    out
}

/// AVX-512 packing (every CPU with AMX has AVX-512 BF16): rounding by `vcvtne2ps2bf16`, which
/// rounds to nearest even as `round_bits` does (except that it flushes denormals, below
/// 1.2e-38, to zero, as the tiles do with their inputs).
#[cfg(target_arch = "x86_64")]
mod simd {
    use std::arch::x86_64::*;
    use std::mem::transmute;

    use super::{ROW_WORDS, TR};

    /// 32 consecutive floats as 16 words (bf16 pairs in memory order).
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub unsafe fn words_of_32(s: *const f32, d: *mut u32) {
        let (lo, hi) = (_mm512_loadu_ps(s), _mm512_loadu_ps(s.add(16)));
        _mm512_storeu_si512(d as *mut __m512i, transmute::<__m512bh, __m512i>(_mm512_cvtne2ps_pbh(hi, lo)));
    }

    /// 16 words whose low halves come from `s0[..16]` and high halves from `s1[..16]`.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    unsafe fn pair_words(s0: *const f32, s1: *const f32) -> __m512i {
        let lo = _mm512_cvtepu16_epi32(transmute::<__m256bh, __m256i>(_mm512_cvtneps_pbh(_mm512_loadu_ps(s0))));
        let hi = _mm512_cvtepu16_epi32(transmute::<__m256bh, __m256i>(_mm512_cvtneps_pbh(_mm512_loadu_ps(s1))));
        _mm512_or_si512(lo, _mm512_slli_epi32::<16>(hi))
    }

    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub unsafe fn store_pair_words(s0: *const f32, s1: *const f32, d: *mut u32) {
        _mm512_storeu_si512(d as *mut __m512i, pair_words(s0, s1));
    }

    /// A left tile from 32 rows (stride `m`) of 16 values each: row `r` of the tile holds the
    /// 16 pairs of column `r`.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub unsafe fn transposed_tile(a: *const f32, m: usize, tile: *mut u32) {
        let mut w = [0u32; ROW_WORDS * TR];
        for j in 0..ROW_WORDS {
            _mm512_storeu_si512(w.as_mut_ptr().add(j * TR) as *mut __m512i, pair_words(a.add(2 * j * m), a.add((2 * j + 1) * m)));
        }
        let column = _mm512_setr_epi32(0, 16, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 192, 208, 224, 240);
        for r in 0..TR {
            let g = _mm512_i32gather_epi32::<4>(_mm512_add_epi32(column, _mm512_set1_epi32(r as i32)), w.as_ptr() as *const i32);
            _mm512_storeu_si512(tile.add(r * ROW_WORDS) as *mut __m512i, g);
        }
    }
}

/// The tile shapes every kernel call uses: tmm0–3 the 2 × 2 output tiles (16 × 16 f32),
/// tmm4–5 two left tiles, tmm6–7 two right tiles (all 16 rows of 64 bytes).
#[repr(C, align(64))]
struct TileConfig([u8; 64]);

impl TileConfig {
    fn new() -> Self {
        let mut c = [0u8; 64];
        c[0] = 1; // palette 1
        for t in 0..8 {
            c[16 + 2 * t] = 64; // bytes per row
            c[48 + t] = TR as u8; // rows
        }
        Self(c)
    }

    /// SAFETY: the tile state must be granted (`amx_available`).
    #[cfg(target_arch = "x86_64")]
    unsafe fn load(&mut self) {
        std::arch::asm!("ldtilecfg [{0}]", in(reg) self.0.as_ptr(), options(nostack));
    }
}

/// SAFETY: after `TileConfig::load` on this thread.
#[cfg(target_arch = "x86_64")]
unsafe fn release() {
    std::arch::asm!("tilerelease", options(nostack, nomem));
}

/// Elsewhere there are no tiles: `amx_available` is false, so nothing below is reached.
#[cfg(not(target_arch = "x86_64"))]
mod simd {
    pub unsafe fn words_of_32(_: *const f32, _: *mut u32) {
        unreachable!("AMX packing called off x86_64")
    }
    pub unsafe fn store_pair_words(_: *const f32, _: *const f32, _: *mut u32) {
        unreachable!("AMX packing called off x86_64")
    }
    pub unsafe fn transposed_tile(_: *const f32, _: usize, _: *mut u32) {
        unreachable!("AMX packing called off x86_64")
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl TileConfig {
    unsafe fn load(&mut self) {
        unreachable!("AMX tiles used off x86_64")
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn release() {}

#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
unsafe fn block(_: *const u32, _: usize, _: *const u32, _: usize, _: usize, _: *mut f32, _: usize, _: bool) {
    unreachable!("AMX tiles used off x86_64")
}

/// The 32 × 32 output block at `c` (rows `ldc` floats apart) plus (`load`) or set to the
/// product of `kb` slices: `a` points at the first of two adjacent left tiles, the next slice's
/// `a_step` words on; `b` likewise for two right tiles.
///
/// SAFETY: tiles configured; every tile addressed lies in its buffer; the block lies in `c`'s.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
unsafe fn block(a: *const u32, a_step: usize, b: *const u32, b_step: usize, kb: usize, c: *mut f32, ldc: usize, load: bool) {
    use std::arch::asm;
    let s = ldc * 4; // bytes per output row
    let (c01, c10, c11) = (c.add(TR), c.add(TR * ldc), c.add(TR * ldc + TR));
    if load {
        asm!(
            "tileloadd tmm0, [{c00} + {s}*1]",
            "tileloadd tmm1, [{c01} + {s}*1]",
            "tileloadd tmm2, [{c10} + {s}*1]",
            "tileloadd tmm3, [{c11} + {s}*1]",
            c00 = in(reg) c, c01 = in(reg) c01, c10 = in(reg) c10, c11 = in(reg) c11, s = in(reg) s,
            options(nostack, readonly),
        );
    } else {
        asm!("tilezero tmm0", "tilezero tmm1", "tilezero tmm2", "tilezero tmm3", options(nostack, nomem));
    }
    for t in 0..kb {
        let (a0, b0) = (a.add(t * a_step), b.add(t * b_step));
        asm!(
            "tileloadd tmm4, [{a0} + {s}*1]",
            "tileloadd tmm5, [{a1} + {s}*1]",
            "tileloadd tmm6, [{b0} + {s}*1]",
            "tileloadd tmm7, [{b1} + {s}*1]",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm3, tmm5, tmm7",
            a0 = in(reg) a0,
            a1 = in(reg) a0.add(TILE_WORDS),
            b0 = in(reg) b0,
            b1 = in(reg) b0.add(TILE_WORDS),
            s = in(reg) 64usize,
            options(nostack, readonly),
        );
    }
    asm!(
        "tilestored [{c00} + {s}*1], tmm0",
        "tilestored [{c01} + {s}*1], tmm1",
        "tilestored [{c10} + {s}*1], tmm2",
        "tilestored [{c11} + {s}*1], tmm3",
        c00 = in(reg) c, c01 = in(reg) c01, c10 = in(reg) c10, c11 = in(reg) c11, s = in(reg) s,
        options(nostack),
    );
}

/// Recycled packing buffers (the same sizes come back for every mini-batch; the packers write
/// every word of what they take).
static WORDS: Pool<u32> = Pool::new(1024, 32);

#[cfg(test)]
mod tests {
    use super::*;

    fn values(len: usize, seed: u64) -> Vec<f32> {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        (0..len)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn rounding_is_to_nearest_even() {
        // 1 + 2^-8 lies halfway between bf16 neighbours 1 and 1 + 2^-7: ties go to the even one (1).
        assert_eq!(round_to_bf16(1.0 + 2f32.powi(-8)), 1.0);
        // 1 + 3·2^-8 lies halfway between 1 + 2^-7 and 1 + 2^-6: the even one is 1 + 2^-6.
        assert_eq!(round_to_bf16(1.0 + 3.0 * 2f32.powi(-8)), 1.0 + 2f32.powi(-6));
        assert_eq!(round_to_bf16(1.0 + 2f32.powi(-8) + 2f32.powi(-20)), 1.0 + 2f32.powi(-7));
        assert_eq!(round_to_bf16(-3.0), -3.0);
        assert!(round_to_bf16(f32::NAN).is_nan());
        assert_eq!(round_to_bf16(f32::INFINITY), f32::INFINITY);
    }

    /// The AMX tiles (where this CPU has them) give the f32 product of the rounded inputs, for
    /// every transpose and accumulate flag and for sizes that are not multiples of the tiles.
    #[test]
    fn tiles_equal_the_rounded_product() {
        if !amx_available() {
            eprintln!("no AMX here: only the rounded f32 path runs");
        }
        for &(m, k, n) in &[(1, 1, 1), (17, 47, 256), (512, 64, 256), (33, 256, 64), (111, 700, 256), (5, 33, 31), (64, 12, 32)] {
            for (ta, tb, acc) in [(false, false, false), (false, true, true), (true, false, false), (true, true, true)] {
                let (a, b) = (values(m * k, 1 + m as u64), values(k * n, 2 + n as u64));
                let start = values(m * n, 3);
                let (mut got, mut want) = (start.clone(), start.clone());
                matmul_bf16(&mut got, &a, &b, m, k, n, ta, tb, acc);
                matmul_rounded(&mut want, &a, &b, m, k, n, ta, tb, acc);
                // Exact products, f32 sums in another order: a few ulps of the sum of |terms|.
                let scale = k as f32 + 1.0;
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!((g - w).abs() <= 1e-6 * scale, "{m}x{k}x{n} ta {ta} tb {tb} acc {acc}: [{i}] {g} against {w}");
                }
                // And it is the product: within bf16 rounding of the f32 one.
                let mut exact = start.clone();
                matmul(&mut exact, &a, &b, m, k, n, ta, tb, acc);
                for (g, e) in got.iter().zip(&exact) {
                    assert!((g - e).abs() <= 2.0 * 2f32.powi(-8) * scale, "{m}x{k}x{n}: {g} against f32 {e}");
                }
            }
        }
    }
}

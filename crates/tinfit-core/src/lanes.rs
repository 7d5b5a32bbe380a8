//! The scan's first look at a row of samples, [`LANES`] at a time: their errors |z − v|, and
//! whether any is above the bar (only then does the scan walk them one by one).
//!
//! Two kernels compute it: a portable one, and on x86-64 one in AVX2 intrinsics, chosen at run
//! time from the CPU. They take every error through the same `f64` operations in the same
//! order: the weights are exact integers, so a lane's weights computed as w + k·step equal
//! those stepped k times; nothing is fused (no FMA). So the two agree bit for bit on every
//! error that can be picked, and the TIN does not depend on the machine. (Lanes outside a
//! triangle are NaN in both, and no NaN is ever above the bar.)

use crate::error::{Error, Result};
use crate::height::Height;
use std::sync::atomic::{AtomicU8, Ordering::Relaxed};

/// Samples per look (four `f64`: one AVX2 register; measured against 2 and 8 for the scalar
/// kernel).
pub const LANES: usize = 4;

/// One way to compute a look. `z` holds 1 to [`LANES`] heights; `e` receives their errors
/// (lanes past `z.len()` are left unspecified); the result says whether one of the first
/// `z.len()` errors is above `bar`.
pub(crate) trait Lanes {
    /// A narrow row, tested sample by sample: the first sample has the exact weights `w`, the
    /// next ones `w + k·step`; a sample outside the triangle (a weight below 0) gets a NaN
    /// height. The height is (w₀·z₀ + w₁·z₁ + w₂·z₂)·inv_d.
    fn narrow<Z: Height>(z: &[Z], w: [f64; 3], step: [f64; 3], zc: [f64; 3], inv_d: f64, bar: f64, e: &mut [f64; LANES]) -> bool;

    /// A stretch of a row's exact span whose first sample is the span's `k0`-th: heights
    /// v₀ + k·Δv.
    fn wide<Z: Height>(z: &[Z], v0: f64, dv: f64, k0: usize, bar: f64, e: &mut [f64; LANES]) -> bool;
}

/// The portable kernel (also the reference the others must equal).
pub(crate) struct Scalar;

impl Lanes for Scalar {
    #[inline(always)]
    fn narrow<Z: Height>(z: &[Z], w: [f64; 3], step: [f64; 3], zc: [f64; 3], inv_d: f64, bar: f64, e: &mut [f64; LANES]) -> bool {
        let mut w = w;
        *e = [f64::NAN; LANES];
        for (lane, z) in z.iter().enumerate() {
            let inside = (w[0] >= 0.0) & (w[1] >= 0.0) & (w[2] >= 0.0);
            let v = if inside { (w[0] * zc[0] + w[1] * zc[1] + w[2] * zc[2]) * inv_d } else { f64::NAN };
            e[lane] = (z.to_f64() - v).abs();
            w = [w[0] + step[0], w[1] + step[1], w[2] + step[2]];
        }
        any_above(e, bar)
    }

    #[inline(always)]
    fn wide<Z: Height>(z: &[Z], v0: f64, dv: f64, k0: usize, bar: f64, e: &mut [f64; LANES]) -> bool {
        *e = [f64::NAN; LANES];
        for (lane, z) in z.iter().enumerate() {
            e[lane] = (z.to_f64() - (v0 + (k0 + lane) as f64 * dv)).abs();
        }
        any_above(e, bar)
    }
}

/// Branch-free, so that the compiler can vectorise it (a NaN lane is never above).
#[inline(always)]
fn any_above(e: &[f64; LANES], bar: f64) -> bool {
    let mut any = false;
    for &v in e {
        any |= v > bar;
    }
    any
}

/// The AVX2 kernel. Its functions are only ever inlined into code compiled with AVX2 enabled
/// and entered after [`active`] found the CPU has it (see `raster::scan_rows`).
#[cfg(target_arch = "x86_64")]
pub(crate) struct Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Avx2, Lanes, LANES};
    use crate::height::Height;
    use std::arch::x86_64::*;

    /// The heights of `z` (1 to 4) in lanes.
    #[inline(always)]
    unsafe fn load<Z: Height>(z: &[Z]) -> __m256d {
        Z::load_first(z.as_ptr(), z.len().min(LANES))
    }

    /// |z − v|, stored to `e`; whether a lane below `n` is above `bar`.
    #[inline(always)]
    unsafe fn finish(z: __m256d, v: __m256d, n: usize, bar: f64, e: &mut [f64; LANES]) -> bool {
        let err = _mm256_andnot_pd(_mm256_set1_pd(-0.0), _mm256_sub_pd(z, v));
        _mm256_storeu_pd(e.as_mut_ptr(), err);
        let above = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(err, _mm256_set1_pd(bar)));
        above & ((1 << n) - 1) != 0
    }

    /// 0, 1, 2, 3.
    #[inline(always)]
    unsafe fn lane_index() -> __m256d {
        _mm256_set_pd(3.0, 2.0, 1.0, 0.0)
    }

    impl Lanes for Avx2 {
        #[inline(always)]
        fn narrow<Z: Height>(z: &[Z], w: [f64; 3], step: [f64; 3], zc: [f64; 3], inv_d: f64, bar: f64, e: &mut [f64; LANES]) -> bool {
            // SAFETY: reached only from AVX2 code on a CPU that has it; `load` reads within `z`.
            unsafe {
                let k = lane_index();
                let weight = |i: usize| _mm256_add_pd(_mm256_set1_pd(w[i]), _mm256_mul_pd(k, _mm256_set1_pd(step[i])));
                let (w0, w1, w2) = (weight(0), weight(1), weight(2));
                let zero = _mm256_setzero_pd();
                let inside = _mm256_and_pd(
                    _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(w0, zero), _mm256_cmp_pd::<_CMP_GE_OQ>(w1, zero)),
                    _mm256_cmp_pd::<_CMP_GE_OQ>(w2, zero),
                );
                let sum = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(w0, _mm256_set1_pd(zc[0])), _mm256_mul_pd(w1, _mm256_set1_pd(zc[1]))),
                    _mm256_mul_pd(w2, _mm256_set1_pd(zc[2])),
                );
                let v = _mm256_blendv_pd(_mm256_set1_pd(f64::NAN), _mm256_mul_pd(sum, _mm256_set1_pd(inv_d)), inside);
                finish(load(z), v, z.len(), bar, e)
            }
        }

        #[inline(always)]
        fn wide<Z: Height>(z: &[Z], v0: f64, dv: f64, k0: usize, bar: f64, e: &mut [f64; LANES]) -> bool {
            // SAFETY: as in `narrow`.
            unsafe {
                let k = _mm256_add_pd(_mm256_set1_pd(k0 as f64), lane_index());
                let v = _mm256_add_pd(_mm256_set1_pd(v0), _mm256_mul_pd(k, _mm256_set1_pd(dv)));
                finish(load(z), v, z.len(), bar, e)
            }
        }
    }
}

/// A way to compute the scan's first look (a `predicates::Kernel` is something else: the
/// geometric predicates).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScanKernel {
    Scalar,
    Avx2,
}

impl ScanKernel {
    /// In declaration order ([`ACTIVE`] stores 1 + the index).
    pub const ALL: [ScanKernel; 2] = [ScanKernel::Scalar, ScanKernel::Avx2];

    pub fn name(self) -> &'static str {
        match self {
            ScanKernel::Scalar => "scalar",
            ScanKernel::Avx2 => "avx2",
        }
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            ScanKernel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            ScanKernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            ScanKernel::Avx2 => false,
        }
    }
}

/// The kernel in use: 0 until first asked, then 1 + its index in [`ScanKernel::ALL`].
static ACTIVE: AtomicU8 = AtomicU8::new(0);

/// The kernel the scans use: the fastest this CPU has, unless [`use_kernel`] chose one.
#[inline]
pub fn active() -> ScanKernel {
    match ACTIVE.load(Relaxed) {
        0 => {
            let best = if ScanKernel::Avx2.available() { ScanKernel::Avx2 } else { ScanKernel::Scalar };
            ACTIVE.store(1 + best as u8, Relaxed);
            best
        }
        k => ScanKernel::ALL[k as usize - 1],
    }
}

/// Makes every scan of the process use `kernel` (by name, `"auto"`: the fastest available);
/// returns the kernel now in use. For tests and benchmarks: the TINs are the same either way.
pub fn use_kernel(name: &str) -> Result<ScanKernel> {
    if name == "auto" {
        ACTIVE.store(0, Relaxed);
        return Ok(active());
    }
    let Some(kernel) = ScanKernel::ALL.into_iter().find(|k| k.name() == name) else {
        return Err(Error::Parameter(format!("scan kernel: expected auto, scalar or avx2, got {name:?}")));
    };
    if !kernel.available() {
        return Err(Error::Parameter(format!("scan kernel {name}: this CPU does not have it")));
    }
    ACTIVE.store(1 + kernel as u8, Relaxed);
    Ok(kernel)
}

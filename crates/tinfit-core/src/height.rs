//! A height sample type: `f32` or `f64`, compared in `f64`, where both convert exactly.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::__m256d;

pub trait Height: Copy + Send + Sync {
    fn to_f64(self) -> f64;

    /// The `n` (1 to 4) consecutive heights from `p`, widened to `f64` lanes; lanes from `n` on
    /// are 0 (the AVX2 scan's load: a masked load reads nothing past the `n`th height).
    ///
    /// # Safety
    /// `p` points at `n` readable heights, and the CPU has AVX.
    #[cfg(target_arch = "x86_64")]
    unsafe fn load_first(p: *const Self, n: usize) -> __m256d;
}

impl Height for f32 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn load_first(p: *const Self, n: usize) -> __m256d {
        use std::arch::x86_64::*;
        if n == 4 {
            return _mm256_cvtps_pd(_mm_loadu_ps(p));
        }
        _mm256_cvtps_pd(_mm_maskload_ps(p, _mm_loadu_si128(FIRST_32[n].as_ptr().cast())))
    }
}

impl Height for f64 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn load_first(p: *const Self, n: usize) -> __m256d {
        use std::arch::x86_64::*;
        if n == 4 {
            return _mm256_loadu_pd(p);
        }
        _mm256_maskload_pd(p, _mm256_loadu_si256(FIRST_64[n].as_ptr().cast()))
    }
}

/// Masks of the first n lanes (all bits set in a lane that loads), for 32- and 64-bit lanes.
#[cfg(target_arch = "x86_64")]
const FIRST_32: [[i32; 4]; 5] = [[0, 0, 0, 0], [-1, 0, 0, 0], [-1, -1, 0, 0], [-1, -1, -1, 0], [-1; 4]];
#[cfg(target_arch = "x86_64")]
const FIRST_64: [[i64; 4]; 5] = [[0, 0, 0, 0], [-1, 0, 0, 0], [-1, -1, 0, 0], [-1, -1, -1, 0], [-1; 4]];

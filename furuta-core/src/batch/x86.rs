//! Lane types in AVX2 and AVX-512 registers, for the batch paths compiled with those features.
//!
//! Their arithmetic calls the `core::arch` intrinsics, which only run on a CPU with the
//! feature. The types are therefore private to the batch module and only ever created inside
//! the `#[target_feature]` functions that [`super::dispatch`] enters after
//! `is_x86_feature_detected!`; there the intrinsics inline into single instructions.

use core::arch::x86_64::{
    __m256d, __m512d, __m512i, _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd,
    _mm256_set1_pd, _mm256_storeu_pd, _mm256_sub_pd, _mm256_xor_pd, _mm512_add_pd, _mm512_div_pd,
    _mm512_loadu_pd, _mm512_loadu_si512, _mm512_mask_blend_pd, _mm512_mul_pd,
    _mm512_permutex2var_pd, _mm512_set1_pd, _mm512_storeu_pd, _mm512_sub_pd,
};
use core::fmt;
use core::mem::size_of;

use core::ops::{Add, Div, Mul, Neg, Sub};
use nalgebra::SVector;

use super::{LaneField, Lanes};

macro_rules! x86_lane {
    (
        $(#[$doc:meta])* $name:ident, $reg:ty, $n:literal,
        $set1:ident, $load:ident, $store:ident, $add:ident, $sub:ident, $mul:ident, $div:ident
        $(; $($fast:tt)*)?
    ) => {
        $(#[$doc])*
        #[derive(Clone, Copy)]
        pub(super) struct $name($reg);

        impl $name {
            #[inline(always)]
            fn to_array(self) -> [f64; $n] {
                let mut a = [0.0; $n];
                // SAFETY: values of this type exist only inside functions compiled with, and
                // entered after detecting, the feature (see the module's documentation);
                // `a` holds `$n` doubles.
                unsafe { $store(a.as_mut_ptr(), self.0) };
                a
            }
        }

        impl PartialEq for $name {
            fn eq(&self, o: &Self) -> bool {
                self.to_array() == o.to_array()
            }
        }

        impl fmt::Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.to_array().fmt(f)
            }
        }

        impl LaneField for $name {
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                // SAFETY: as in `to_array`.
                $name(unsafe { $set1(x) })
            }
        }

        impl Lanes for $name {
            const LANES: usize = $n;
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
                let mut a = [0.0; $n];
                for (k, x) in a.iter_mut().enumerate() {
                    *x = f(k);
                }
                // SAFETY: as in `to_array`; `a` holds `$n` doubles.
                $name(unsafe { $load(a.as_ptr()) })
            }
            #[inline(always)]
            fn lane(self, k: usize) -> f64 {
                self.to_array()[k]
            }
            $($($fast)*)?
        }

        x86_lane!(@op $name, Add, add, $add);
        x86_lane!(@op $name, Sub, sub, $sub);
        x86_lane!(@op $name, Mul, mul, $mul);
        x86_lane!(@op $name, Div, div, $div);

        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                $name::negate(self)
            }
        }
    };
    (@op $name:ident, $tr:ident, $f:ident, $intr:ident) => {
        impl $tr for $name {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: as in `to_array`.
                $name(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}

x86_lane!(
    /// Four `f64` lanes in one AVX register.
    Avx2x4, __m256d, 4,
    _mm256_set1_pd, _mm256_loadu_pd, _mm256_storeu_pd,
    _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd
);

x86_lane!(
    /// Eight `f64` lanes in one AVX-512 register.
    Avx512x8, __m512d, 8,
    _mm512_set1_pd, _mm512_loadu_pd, _mm512_storeu_pd,
    _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd;
    #[inline(always)]
    fn pack<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        if size_of::<SVector<f64, N>>() == 8 * N {
            Self::pack_fast(xs)
        } else {
            let xs = &xs[..8];
            core::array::from_fn(|i| Self::from_fn(|k| xs[k][i]))
        }
    }
    #[inline(always)]
    fn unpack<const N: usize>(x: &[Self; N], out: &mut [SVector<f64, N>]) {
        if size_of::<SVector<f64, N>>() == 8 * N {
            Self::unpack_fast(x, out);
        } else {
            for (k, o) in out[..8].iter_mut().enumerate() {
                for (o, x) in o.iter_mut().zip(x) {
                    *o = x.lane(k);
                }
            }
        }
    }
);

impl Avx2x4 {
    /// `−x`: the sign bits flipped, as `-` does on `f64` (`0 − x` would give +0 for +0).
    #[inline(always)]
    fn negate(x: Self) -> Self {
        // SAFETY: as in `to_array`.
        Avx2x4(unsafe { _mm256_xor_pd(_mm256_set1_pd(-0.0), x.0) })
    }
}

impl Avx512x8 {
    /// `−x` as `(−1) · x`, which IEEE 754 makes an exact sign flip (AVX-512F has no `xor_pd`,
    /// which is AVX-512DQ).
    #[inline(always)]
    fn negate(x: Self) -> Self {
        // SAFETY: as in `to_array`.
        Avx512x8(unsafe { _mm512_mul_pd(_mm512_set1_pd(-1.0), x.0) })
    }
}

/// Lane `k` of 8 lanes from two registers `a`, `b` (`idx[k]` < 8: from `a`, else from `b`).
#[inline(always)]
fn idx(v: [i64; 8]) -> __m512i {
    // SAFETY: as in `to_array`; `v` holds 64 bytes.
    unsafe { _mm512_loadu_si512(v.as_ptr().cast()) }
}

/// Element `e` of a block of registers `regs` (8 doubles each), gathered into lane `k` for the
/// `(k, e)` of `wanted`, by one two-source permutation per pair of registers and a blend.
#[inline(always)]
fn gather(regs: &[__m512d], wanted: [usize; 8]) -> __m512d {
    let mut acc = regs[wanted[0] / 8];
    let (lo, hi) = (
        wanted.iter().min().copied().unwrap_or(0) / 8,
        wanted.iter().max().copied().unwrap_or(0) / 8,
    );
    let mut r = lo;
    while r <= hi {
        let mut index = [0i64; 8];
        let mut mask = 0u8;
        for (k, &e) in wanted.iter().enumerate() {
            if e / 8 == r || e / 8 == r + 1 {
                index[k] = (e - 8 * r) as i64;
                mask |= 1 << k;
            }
        }
        if mask != 0 {
            let b = regs[(r + 1).min(hi)];
            // SAFETY: as in `to_array`.
            let p = unsafe { _mm512_permutex2var_pd(regs[r], idx(index), b) };
            acc = if r == lo || mask == 0xff {
                p
            } else {
                // SAFETY: as in `to_array`.
                unsafe { _mm512_mask_blend_pd(mask, acc, p) }
            };
        }
        r += 2;
    }
    acc
}

impl Avx512x8 {
    /// [`Lanes::pack`] by whole-register loads and permutations (the vectors are contiguous).
    #[inline(always)]
    fn pack_fast<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        let xs = &xs[..8];
        let base: *const f64 = xs.as_ptr().cast();
        // SAFETY: `SVector<f64, N>` is `[f64; N]` (`repr(C)` over a transparent array, checked
        // by the caller's size test), so `xs` is 8 N contiguous doubles; as in `to_array`.
        let regs: [__m512d; N] =
            core::array::from_fn(|r| unsafe { _mm512_loadu_pd(base.add(8 * r)) });
        core::array::from_fn(|i| Avx512x8(gather(&regs, core::array::from_fn(|k| i + N * k))))
    }

    /// [`Lanes::unpack`] by permutations and whole-register stores.
    #[inline(always)]
    fn unpack_fast<const N: usize>(x: &[Self; N], out: &mut [SVector<f64, N>]) {
        let out = &mut out[..8];
        let base: *mut f64 = out.as_mut_ptr().cast();
        let regs: [__m512d; N] = core::array::from_fn(|i| x[i].0);
        for r in 0..N {
            // Element `8 r + j` of the output block is component `(8 r + j) % N` of state
            // `(8 r + j) / N`: lane `(8 r + j) / N` of register `(8 r + j) % N`.
            let v = gather(
                &regs,
                core::array::from_fn(|j| {
                    let e = 8 * r + j;
                    (e % N) * 8 + e / N
                }),
            );
            // SAFETY: as in `pack_fast`.
            unsafe { _mm512_storeu_pd(base.add(8 * r), v) };
        }
    }
}

//! Lane types in AVX2 and AVX-512 registers, for the batch paths compiled with those features.
//!
//! Their arithmetic calls the `core::arch` intrinsics, which only run on a CPU with the
//! feature. The types are therefore private to the batch module and only ever created inside
//! the `#[target_feature]` functions that [`super::dispatch`] enters after
//! `is_x86_feature_detected!`; there the intrinsics inline into single instructions.

use core::arch::x86_64::{
    __m256d, __m512d, _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd,
    _mm256_set1_pd, _mm256_storeu_pd, _mm256_sub_pd, _mm256_xor_pd, _mm512_add_pd,
    _mm512_div_pd, _mm512_loadu_pd, _mm512_mul_pd, _mm512_set1_pd, _mm512_storeu_pd,
    _mm512_sub_pd,
};
use core::fmt;
use core::ops::{Add, Div, Mul, Neg, Sub};

use super::{LaneField, Lanes};

macro_rules! x86_lane {
    (
        $(#[$doc:meta])* $name:ident, $reg:ty, $n:literal,
        $set1:ident, $load:ident, $store:ident, $add:ident, $sub:ident, $mul:ident, $div:ident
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
    _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd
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

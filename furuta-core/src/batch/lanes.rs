//! The arithmetic the generated code needs, and lane types that carry several `f64` at once.

use core::fmt::Debug;
use core::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::SVector;
use simba::scalar::SupersetOf;
use simba::simd::SimdRealField;

/// The arithmetic of the generated methods: `+`, `−`, `×`, `÷`, negation and constants from
/// `f64`, nothing else (no comparisons, no branches, no square roots, no `ComplexField`).
///
/// Every scalar type the models already ran on implements it through the blanket
/// implementation over simba's [`SimdRealField`] (`f64`, `f32`, num-dual's dual numbers, and
/// simba's own SIMD types such as `WideF64x4`), and so do the lane types of this module,
/// [`F64x4`] and [`F64x8`] (portable arrays of lanes; the baseline batch path runs on
/// [`F64x4`]), which evaluate one generated method on 4 or 8 states at once.
///
/// ```
/// use furuta_core::batch::{F64x4, LaneField};
/// let x = F64x4::from_f64(2.0) * F64x4([1.0, 2.0, 3.0, 4.0]) - F64x4::from_f64(1.0);
/// assert_eq!(x, F64x4([1.0, 3.0, 5.0, 7.0]));
/// assert_eq!(<f64 as LaneField>::from_f64(0.5), 0.5);
/// ```
pub trait LaneField:
    Copy
    + PartialEq
    + Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `x` in every lane.
    fn from_f64(x: f64) -> Self;
}

impl<T: SimdRealField + Copy> LaneField for T {
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        <T as SupersetOf<f64>>::from_subset(&x)
    }
}

/// A lane type holding `LANES` values of `f64`: what the batch functions pack states into.
///
/// ```
/// use furuta_core::batch::{F64x8, Lanes};
/// let x = F64x8::from_fn(|k| k as f64);
/// assert_eq!(F64x8::LANES, 8);
/// assert_eq!(x.lane(5), 5.0);
/// ```
pub trait Lanes: LaneField {
    /// Number of lanes.
    const LANES: usize;
    /// The lane type whose lane `k` is `f(k)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// The value of lane `k` (`k < LANES`).
    fn lane(self, k: usize) -> f64;

    /// Writes lane `k` to `out[k]` for every lane.
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        for (k, o) in out[..Self::LANES].iter_mut().enumerate() {
            *o = self.lane(k);
        }
    }

    /// The vectors `xs[0..LANES]` transposed: component `i` of the result holds component `i`
    /// of `xs[k]` in lane `k`.
    #[inline(always)]
    fn pack<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        let xs = &xs[..Self::LANES];
        let mut a = [Self::from_f64(0.0); N];
        for (i, x) in a.iter_mut().enumerate() {
            *x = Self::from_fn(|k| xs[k][i]);
        }
        a
    }

    /// The inverse of [`pack`](Self::pack): lane `k` of `x` written to `out[k]`.
    #[inline(always)]
    fn unpack<const N: usize>(x: &[Self; N], out: &mut [SVector<f64, N>]) {
        Self::unpack_by(x, out, |v| &mut v.data.0[0]);
    }

    /// Lane `k` of `x` written to `row(&mut out[k])`, for every lane: the transposition of
    /// [`unpack`](Self::unpack) into a part of each output (a column of a matrix, say).
    ///
    /// ```
    /// use furuta_core::batch::{F64x4, Lanes};
    /// let x = [F64x4([1.0, 2.0, 3.0, 4.0]), F64x4([5.0, 6.0, 7.0, 8.0])];
    /// let mut out = [[0.0; 3]; 4];
    /// F64x4::unpack_by(&x, &mut out, |o| (&mut o[1..]).try_into().unwrap());
    /// assert_eq!(out[2], [0.0, 3.0, 7.0]);
    /// ```
    #[inline(always)]
    fn unpack_by<T, const N: usize>(
        x: &[Self; N],
        out: &mut [T],
        mut row: impl FnMut(&mut T) -> &mut [f64; N],
    ) {
        for (k, o) in out[..Self::LANES].iter_mut().enumerate() {
            for (o, x) in row(o).iter_mut().zip(x) {
                *o = x.lane(k);
            }
        }
    }
}

macro_rules! lane_type {
    ($(#[$doc:meta])* $name:ident, $n:literal, $align:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[repr(C, align($align))]
        pub struct $name(pub [f64; $n]);

        impl LaneField for $name {
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                $name([x; $n])
            }
        }

        impl Lanes for $name {
            const LANES: usize = $n;
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
                let mut r = [0.0; $n];
                for (k, x) in r.iter_mut().enumerate() {
                    *x = f(k);
                }
                $name(r)
            }
            #[inline(always)]
            fn lane(self, k: usize) -> f64 {
                self.0[k]
            }
        }

        lane_type!(@op $name, $n, Add, add, +);
        lane_type!(@op $name, $n, Sub, sub, -);
        lane_type!(@op $name, $n, Mul, mul, *);
        lane_type!(@op $name, $n, Div, div, /);

        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                let mut r = self.0;
                for x in &mut r {
                    *x = -*x;
                }
                $name(r)
            }
        }
    };
    (@op $name:ident, $n:literal, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $name {
            type Output = Self;
            #[inline(always)]
            #[allow(clippy::assign_op_pattern)] // `$op` is a binary operator token.
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for k in 0..$n {
                    r[k] = r[k] $op o.0[k];
                }
                $name(r)
            }
        }
    };
}

lane_type!(
    /// Four `f64` lanes, one AVX2 register. Lane-wise IEEE arithmetic: each lane rounds
    /// exactly as the same `f64` operation would (no fused multiply–adds are formed).
    ///
    /// ```
    /// use furuta_core::batch::F64x4;
    /// let a = F64x4([1.0, 2.0, 3.0, 4.0]);
    /// assert_eq!(a / a, F64x4([1.0; 4]));
    /// assert_eq!(-a, F64x4([-1.0, -2.0, -3.0, -4.0]));
    /// ```
    F64x4,
    4,
    32
);

lane_type!(
    /// Eight `f64` lanes, one AVX-512 register. Lane-wise IEEE arithmetic, like [`F64x4`].
    ///
    /// ```
    /// use furuta_core::batch::F64x8;
    /// let a = F64x8([2.0; 8]);
    /// assert_eq!(a * a + a, F64x8([6.0; 8]));
    /// ```
    F64x8,
    8,
    64
);

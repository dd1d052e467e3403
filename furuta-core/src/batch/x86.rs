//! Lane types in AVX2 and AVX-512 registers, for the batch paths compiled with those features.
//!
//! Their arithmetic calls the `core::arch` intrinsics, which only run on a CPU with the
//! feature. The types are therefore private to the batch module and only ever created inside
//! the `#[target_feature]` functions that [`super::dispatch`] enters after
//! `is_x86_feature_detected!`; there the intrinsics inline into single instructions.

use core::arch::x86_64::{
    __m256d, __m512d, __m512i, _mm256_add_pd, _mm256_castpd128_pd256, _mm256_castpd256_pd128,
    _mm256_div_pd, _mm256_extractf128_pd, _mm256_insertf128_pd, _mm256_loadu_pd, _mm256_mul_pd,
    _mm256_set1_pd, _mm256_set_pd, _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
    _mm256_unpackhi_pd, _mm256_unpacklo_pd, _mm256_xor_pd, _mm512_add_pd, _mm512_div_pd,
    _mm512_extractf64x4_pd, _mm512_loadu_pd, _mm512_loadu_si512, _mm512_mask_blend_pd,
    _mm512_mul_pd, _mm512_permutex2var_pd, _mm512_set1_pd, _mm512_storeu_pd, _mm512_sub_pd,
    _mm_cvtsd_f64, _mm_loadu_pd, _mm_storeu_pd, _mm_unpackhi_pd,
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
            #[inline(always)]
            fn store(self, out: &mut [f64]) {
                let out = &mut out[..$n];
                // SAFETY: as in `to_array`; `out` holds `$n` doubles.
                unsafe { $store(out.as_mut_ptr(), self.0) };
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
    _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd;
    #[inline(always)]
    fn pack<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        Self::pack_pairs(xs)
    }
    #[inline(always)]
    fn unpack_by<T, const N: usize>(
        x: &[Self; N],
        out: &mut [T],
        row: impl FnMut(&mut T) -> &mut [f64; N],
    ) {
        Self::unpack_pairs(x, out, row);
    }
);

x86_lane!(
    /// Eight `f64` lanes in one AVX-512 register.
    Avx512x8, __m512d, 8,
    _mm512_set1_pd, _mm512_loadu_pd, _mm512_storeu_pd,
    _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd;
    #[inline(always)]
    fn pack<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        if N <= MAX_N && size_of::<SVector<f64, N>>() == 8 * N {
            Self::pack_fast(xs)
        } else {
            let xs = &xs[..8];
            let mut a = [Self::from_f64(0.0); N];
            for (i, x) in a.iter_mut().enumerate() {
                *x = Self::from_fn(|k| xs[k][i]);
            }
            a
        }
    }
    #[inline(always)]
    fn unpack_by<T, const N: usize>(
        x: &[Self; N],
        out: &mut [T],
        mut row: impl FnMut(&mut T) -> &mut [f64; N],
    ) {
        // Two halves of four lanes, each as on AVX2.
        let zero = Self::from_f64(0.0).half::<0>();
        let (mut lo, mut hi) = ([zero; N], [zero; N]);
        for ((l, h), x) in lo.iter_mut().zip(hi.iter_mut()).zip(x) {
            (*l, *h) = (x.half::<0>(), x.half::<1>());
        }
        let (a, b) = out[..8].split_at_mut(4);
        unpack4(&lo, a, &mut row);
        unpack4(&hi, b, &mut row);
    }
    #[inline(always)]
    fn unpack<const N: usize>(x: &[Self; N], out: &mut [SVector<f64, N>]) {
        if N <= MAX_N && size_of::<SVector<f64, N>>() == 8 * N {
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

impl Avx2x4 {
    /// [`Lanes::pack`] two components at a time: the pair of each of the four states is one
    /// 128-bit load, states 0 and 2 (1 and 3) share a register, and one unpack of the two
    /// registers gives each component. An odd last component is gathered lane by lane.
    #[inline(always)]
    fn pack_pairs<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        let xs = &xs[..4];
        let r: [&[f64; N]; 4] = [
            &xs[0].data.0[0],
            &xs[1].data.0[0],
            &xs[2].data.0[0],
            &xs[3].data.0[0],
        ];
        let mut out = [Self::from_f64(0.0); N];
        for p in 0..N / 2 {
            let i = 2 * p;
            // SAFETY: as in `to_array`; `i + 1 < N`, so each 128-bit load reads two doubles of
            // one state's array.
            unsafe {
                let half = |k: usize| _mm_loadu_pd(r[k].as_ptr().add(i));
                let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(half(0)), half(2));
                let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(half(1)), half(3));
                out[i] = Avx2x4(_mm256_unpacklo_pd(a, b));
                out[i + 1] = Avx2x4(_mm256_unpackhi_pd(a, b));
            }
        }
        if N % 2 == 1 {
            let i = N - 1;
            // SAFETY: as in `to_array`.
            out[i] = Avx2x4(unsafe { _mm256_set_pd(r[3][i], r[2][i], r[1][i], r[0][i]) });
        }
        out
    }

    /// [`Lanes::unpack_by`] two components at a time, the inverse of
    /// [`pack_pairs`](Self::pack_pairs).
    #[inline(always)]
    fn unpack_pairs<T, const N: usize>(
        x: &[Self; N],
        out: &mut [T],
        row: impl FnMut(&mut T) -> &mut [f64; N],
    ) {
        // SAFETY: as in `to_array`.
        let mut regs = [unsafe { _mm256_setzero_pd() }; N];
        for (r, x) in regs.iter_mut().zip(x) {
            *r = x.0;
        }
        unpack4(&regs, &mut out[..4], row);
    }
}

/// Lane `k` of the registers `x` written to `row(&mut out[k])`, `k < 4`: one unpack per pair
/// of components and 128-bit stores of its halves (an odd last component lane by lane).
#[inline(always)]
fn unpack4<T, const N: usize>(
    x: &[__m256d; N],
    out: &mut [T],
    mut row: impl FnMut(&mut T) -> &mut [f64; N],
) {
    let out = &mut out[..4];
    // SAFETY (every block of this function): as in `to_array`.
    let zero = unsafe { _mm256_setzero_pd() };
    let (mut lo, mut hi) = ([zero; N], [zero; N]);
    for p in 0..N / 2 {
        // Lanes 0 and 2 (`lo`), 1 and 3 (`hi`) of components `2p` and `2p + 1`.
        unsafe {
            lo[p] = _mm256_unpacklo_pd(x[2 * p], x[2 * p + 1]);
            hi[p] = _mm256_unpackhi_pd(x[2 * p], x[2 * p + 1]);
        }
    }
    let last = if N % 2 == 1 { x[N - 1] } else { zero };
    let (last_lo, last_hi) = unsafe {
        (
            _mm256_castpd256_pd128(last),
            _mm256_extractf128_pd::<1>(last),
        )
    };
    for (k, o) in out.iter_mut().enumerate() {
        let r = row(o);
        for p in 0..N / 2 {
            let v = unsafe {
                match k {
                    0 => _mm256_castpd256_pd128(lo[p]),
                    1 => _mm256_castpd256_pd128(hi[p]),
                    2 => _mm256_extractf128_pd::<1>(lo[p]),
                    _ => _mm256_extractf128_pd::<1>(hi[p]),
                }
            };
            // SAFETY: as in `to_array`; `2p + 1 < N`: two doubles of `r`.
            unsafe { _mm_storeu_pd(r.as_mut_ptr().add(2 * p), v) };
        }
        if N % 2 == 1 {
            r[N - 1] = unsafe {
                match k {
                    0 => _mm_cvtsd_f64(last_lo),
                    1 => _mm_cvtsd_f64(_mm_unpackhi_pd(last_lo, last_lo)),
                    2 => _mm_cvtsd_f64(last_hi),
                    _ => _mm_cvtsd_f64(_mm_unpackhi_pd(last_hi, last_hi)),
                }
            };
        }
    }
}

impl Avx512x8 {
    /// Lanes `4 H..4 H + 4`.
    #[inline(always)]
    fn half<const H: i32>(self) -> __m256d {
        // SAFETY: as in `to_array`.
        unsafe { _mm512_extractf64x4_pd::<H>(self.0) }
    }

    /// `−x` as `(−1) · x`, which IEEE 754 makes an exact sign flip (AVX-512F has no `xor_pd`,
    /// which is AVX-512DQ).
    #[inline(always)]
    fn negate(x: Self) -> Self {
        // SAFETY: as in `to_array`.
        Avx512x8(unsafe { _mm512_mul_pd(_mm512_set1_pd(-1.0), x.0) })
    }
}

/// One two-source permutation of a transposition: registers `reg` and `reg + 1` (or `reg`
/// twice at the end), permuted by `idx`, blended into the lanes of `mask`.
#[derive(Clone, Copy)]
struct Step {
    reg: usize,
    next: usize,
    mask: u8,
    idx: [i64; 8],
}

/// The most steps one output register needs; transpositions of more than
/// `2 (MAX_STEPS − 1)` registers take the element-wise path.
const MAX_STEPS: usize = 7;

/// Largest vector length transposed by permutations.
const MAX_N: usize = 2 * (MAX_STEPS - 1);

/// The steps that gather flat element `wanted[k]` of a block of `n` registers into lane `k`.
const fn steps(wanted: [usize; 8], n: usize) -> [Step; MAX_STEPS] {
    let mut out = [Step {
        reg: 0,
        next: 0,
        mask: 0,
        idx: [0; 8],
    }; MAX_STEPS];
    let (mut lo, mut hi) = (usize::MAX, 0);
    let mut k = 0;
    while k < 8 {
        let r = wanted[k] / 8;
        if r < lo {
            lo = r;
        }
        if r > hi {
            hi = r;
        }
        k += 1;
    }
    let mut r = lo;
    let mut s = 0;
    while r <= hi && s < MAX_STEPS {
        let mut step = Step {
            reg: r,
            next: if r + 1 < n { r + 1 } else { r },
            mask: 0,
            idx: [0; 8],
        };
        let mut k = 0;
        while k < 8 {
            let e = wanted[k];
            if e / 8 == r || e / 8 == r + 1 {
                step.idx[k] = (e - 8 * r) as i64;
                step.mask |= 1 << k;
            }
            k += 1;
        }
        if step.mask != 0 {
            out[s] = step;
            s += 1;
        }
        r += 2;
    }
    out
}

/// The transposition tables of vectors of `N` components, computed at compile time.
struct Plan<const N: usize>;

impl<const N: usize> Plan<N> {
    /// Component `i` of the packed lanes: element `i + N k` of the block of 8 states.
    const PACK: [[Step; MAX_STEPS]; N] = Self::table(false);
    /// Register `r` of the unpacked block: element `8 r + j` is component `(8 r + j) % N` of
    /// state `(8 r + j) / N`, lane `(8 r + j) / N` of packed register `(8 r + j) % N`.
    const UNPACK: [[Step; MAX_STEPS]; N] = Self::table(true);

    /// The steps of each of the `N` output registers: lane `k` of register `r` takes element
    /// `r + N k` (packing) or `((8 r + k) % N) · 8 + (8 r + k) / N` (unpacking) of the input.
    const fn table(unpack: bool) -> [[Step; MAX_STEPS]; N] {
        let mut out = [[Step {
            reg: 0,
            next: 0,
            mask: 0,
            idx: [0; 8],
        }; MAX_STEPS]; N];
        let mut r = 0;
        while r < N {
            let mut wanted = [0; 8];
            let mut k = 0;
            while k < 8 {
                let e = 8 * r + k;
                wanted[k] = if unpack {
                    (e % N) * 8 + e / N
                } else {
                    r + N * k
                };
                k += 1;
            }
            out[r] = steps(wanted, N);
            r += 1;
        }
        out
    }
}

/// Runs the steps of one output register over `regs`.
#[inline(always)]
fn gather(regs: &[__m512d], steps: &[Step; MAX_STEPS]) -> __m512d {
    let run = |s: &Step| {
        // SAFETY: as in `to_array`; `idx` holds 64 bytes.
        unsafe {
            let idx: __m512i = _mm512_loadu_si512(s.idx.as_ptr().cast());
            _mm512_permutex2var_pd(regs[s.reg], idx, regs[s.next])
        }
    };
    let mut acc = run(&steps[0]);
    for s in &steps[1..] {
        if s.mask == 0 {
            break;
        }
        // SAFETY: as in `to_array`.
        acc = unsafe { _mm512_mask_blend_pd(s.mask, acc, run(s)) };
    }
    acc
}

impl Avx512x8 {
    /// [`Lanes::pack`] by whole-register loads and permutations (the vectors are contiguous).
    #[inline(always)]
    fn pack_fast<const N: usize>(xs: &[SVector<f64, N>]) -> [Self; N] {
        let xs = &xs[..8];
        let base: *const f64 = xs.as_ptr().cast();
        // SAFETY: as in `to_array`.
        let mut regs = [unsafe { _mm512_set1_pd(0.0) }; N];
        for (r, x) in regs.iter_mut().enumerate() {
            // SAFETY: `SVector<f64, N>` is `[f64; N]` (`repr(C)` over a transparent array,
            // checked by the caller's size test), so `xs` is 8 N contiguous doubles; as in
            // `to_array`.
            *x = unsafe { _mm512_loadu_pd(base.add(8 * r)) };
        }
        let mut out = [Avx512x8::from_f64(0.0); N];
        for (o, steps) in out.iter_mut().zip(&Plan::<N>::PACK) {
            *o = Avx512x8(gather(&regs, steps));
        }
        out
    }

    /// [`Lanes::unpack`] by permutations and whole-register stores.
    #[inline(always)]
    fn unpack_fast<const N: usize>(x: &[Self; N], out: &mut [SVector<f64, N>]) {
        let out = &mut out[..8];
        let base: *mut f64 = out.as_mut_ptr().cast();
        // SAFETY: as in `to_array`.
        let mut regs = [unsafe { _mm512_set1_pd(0.0) }; N];
        for (r, x) in regs.iter_mut().zip(x) {
            *r = x.0;
        }
        for (r, steps) in Plan::<N>::UNPACK.iter().enumerate() {
            let v = gather(&regs, steps);
            // SAFETY: as in `pack_fast`.
            unsafe { _mm512_storeu_pd(base.add(8 * r), v) };
        }
    }
}

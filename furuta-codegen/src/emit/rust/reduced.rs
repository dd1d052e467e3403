//! The reduced system `A w = c` bound in a body, and the accelerations `q̈_i = B_i w_i −
//! |q̇_i|² q_i` from its solution `w`.

use super::body::Body;
use super::EmitCtx;
use crate::check::{Checked, Manifold};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::graph::Id;
use crate::symbolic::poly::{Coeff, Poly};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The reduced system `A w = c` of a function, bound as locals: the lower triangle of `A`
/// (`None` at structural zeros), `c`, and each link's `|q̇_i|²`.
pub(super) struct System {
    pub(super) a: Vec<Vec<Option<TokenStream>>>,
    pub(super) c: Vec<Option<TokenStream>>,
    pub(super) speeds: Vec<Ident>,
}

/// Puts `A`, `c`, `|q̇_i|²` and the `extra` polynomials into the body's one graph (so that they
/// share subexpressions), binds `A`, `c` and the speeds, and returns the roots of `extra`
/// (emitted later by the caller, where it needs them).
pub(super) fn bind_system(b: &mut Body, mech: &Mechanics, extra: &[&Poly]) -> (System, Vec<Id>) {
    let r = &mech.reduced;
    let n = r.a.rows;
    let mut polys: Vec<&Poly> = Vec::new();
    let mut index = Vec::new();
    for i in 0..n {
        for j in 0..=i {
            if !r.a.at(i, j).is_zero() {
                index.push((i, j));
                polys.push(r.a.at(i, j));
            }
        }
    }
    let nz_a = polys.len();
    for i in 0..n {
        polys.push(r.c.at(i, 0));
    }
    // |q̇_i|² (ω_i² on a link written through ω), in the same graph as A and c so that a copy
    // inside c is computed once.
    let speeds: Vec<Poly> = (0..mech.links.len()).map(|i| mech.speed(i)).collect();
    let nz_c = polys.len();
    polys.extend(speeds.iter());
    let nz_v = polys.len();
    polys.extend(extra.iter().copied());
    let roots = b.roots(&polys);
    let mut a: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
    for (k, &(i, j)) in index.iter().enumerate() {
        let e = b.expr(roots[k]);
        let nm = format_ident!("_a{}_{}", i, j);
        b.bind_named(&nm, e);
        a[i][j] = Some(quote!(#nm));
    }
    let mut c: Vec<Option<TokenStream>> = Vec::new();
    for i in 0..n {
        if r.c.at(i, 0).is_zero() {
            c.push(None);
            continue;
        }
        let e = b.expr(roots[nz_a + i]);
        let nm = format_ident!("_c{}", i);
        b.bind_named(&nm, e);
        c.push(Some(quote!(#nm)));
    }
    let speeds: Vec<Ident> = (0..mech.links.len())
        .map(|li| {
            let e = b.expr(roots[nz_c + li]);
            let nm = format_ident!("_v{}", li);
            b.bind_named(&nm, e);
            nm
        })
        .collect();
    (System { a, c, speeds }, roots[nz_v..].to_vec())
}

/// The operations of the reduced system as `forward_dynamics` binds it (`A`, `c`, `|q̇_i|²`
/// and the locals they read, such as the tangential rates `ω_i`), counted by the builders: the
/// measure by which [`crate::mechanics::omega`] decides whether to write velocities through `ω`.
pub fn system_ops(m: &Checked, mech: &Mechanics) -> u32 {
    let names = Names::new(m);
    let offsets: Vec<usize> = mech
        .links
        .iter()
        .scan(0, |acc, l| {
            let o = *acc;
            *acc += l.q.len();
            Some(o)
        })
        .collect();
    let ctx = EmitCtx {
        krate: m.krate.clone(),
        offsets,
        nq: mech.links.iter().map(|l| l.q.len()).sum(),
    };
    let mut b = Body::new(&names);
    let _ = bind_system(&mut b, mech, &[]);
    let (_, ops) = b.finish(&ctx);
    ops.total()
}

/// `B_i w` for one link: `w S q` on S¹ (one unknown), `w × q` on S² (three); `None` for
/// structurally zero components.
pub(super) fn tangent_map(
    b: &mut Body,
    manifold: Manifold,
    q: &[Ident],
    w: &[Option<TokenStream>],
) -> Vec<Option<TokenStream>> {
    let name = |q: &Ident| quote!(#q);
    match manifold {
        Manifold::S1 => {
            let (q1, q2) = (name(&q[0]), name(&q[1]));
            match &w[0] {
                None => vec![None, None],
                Some(w0) => {
                    let t1 = b.mul(w0, &q2);
                    vec![Some(b.neg(&t1)), Some(b.mul(w0, &q1))]
                }
            }
        }
        Manifold::S2 => {
            // (w × q)_k = w_a q_b − w_b q_a for (k, a, b) cyclic.
            let mut cross = |a: usize, bb: usize| -> Option<TokenStream> {
                let (qa, qb) = (name(&q[bb]), name(&q[a]));
                let t1 = w[a].as_ref().map(|wa| b.mul(wa, &qa));
                let t2 = w[bb].as_ref().map(|wb| b.mul(wb, &qb));
                match (t1, t2) {
                    (Some(x), Some(y)) => Some(b.sub(&x, &y)),
                    (Some(x), None) => Some(x),
                    (None, Some(y)) => Some(b.neg(&y)),
                    (None, None) => None,
                }
            };
            vec![cross(1, 2), cross(2, 0), cross(0, 1)]
        }
    }
}

/// Offsets of each link's block in the reduced unknowns `w`.
pub(super) fn reduced_offsets(mech: &Mechanics) -> Vec<usize> {
    mech.reduced
        .sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect()
}

/// The link components' local names, and registers them (and the velocities) as used.
pub(super) fn link_idents(
    b: &mut Body,
    names: &Names,
    mech: &Mechanics,
) -> Vec<(Vec<Ident>, Vec<Ident>)> {
    mech.links
        .iter()
        .map(|link| {
            for &s in link.q.iter().chain(&link.qd) {
                b.use_sym(s);
            }
            (
                link.q.iter().map(|&s| names.rust(s)).collect(),
                link.qd.iter().map(|&s| names.rust(s)).collect(),
            )
        })
        .collect()
}

/// `q̈_i = B_i w_i − |q̇_i|² q_i` for every link, in ambient order.
pub(super) fn accelerations(
    b: &mut Body,
    mech: &Mechanics,
    ids: &[(Vec<Ident>, Vec<Ident>)],
    speeds: &[Ident],
    w: &[Option<TokenStream>],
) -> Vec<TokenStream> {
    let woff = reduced_offsets(mech);
    let mut outs = Vec::new();
    for (li, (q, _)) in ids.iter().enumerate() {
        let v2 = &speeds[li];
        let zero = b.konst(&Coeff::from_integer(0.into()));
        let size = mech.reduced.sizes[li];
        let tangent = tangent_map(b, mech.manifolds[li], q, &w[woff[li]..woff[li] + size]);
        for (k, t) in tangent.into_iter().enumerate() {
            let qk = &q[k];
            let centripetal = b.mul(&quote!(#v2), &quote!(#qk));
            outs.push(b.sub(&t.unwrap_or_else(|| zero.clone()), &centripetal));
        }
    }
    outs
}

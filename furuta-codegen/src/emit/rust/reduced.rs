//! The reduced system `A w = c` bound in a body, and the accelerations `q̈_i = B_i w_i −
//! |q̇_i|² q_i` from its solution `w`.

use super::body::Body;
use super::solve::{combine, Plan, Solved};
use super::EmitCtx;
use crate::check::{Checked, Manifold};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::graph::Id;
use crate::symbolic::poly::{Coeff, Poly};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The system a [`Plan`] solves, bound as locals: the lower triangle of its matrix (`None` at
/// structural zeros), its right-hand side (kept indices), each link's `|q̇_i|²`, and for each
/// eliminated block `1/μ`, `A_k,kept` and `c_k`.
pub(super) struct System {
    pub(super) a: Vec<Vec<Option<TokenStream>>>,
    pub(super) c: Vec<Option<TokenStream>>,
    pub(super) speeds: Vec<Ident>,
    pub(super) inv_mu: Vec<TokenStream>,
    pub(super) back_a: Vec<Vec<Vec<Option<TokenStream>>>>,
    pub(super) back_c: Vec<Vec<Option<TokenStream>>>,
}

/// Pushes an entry's nonzero parts onto `polys`; their indices (see `solve::combine`).
fn push_parts<'p>(polys: &mut Vec<&'p Poly>, parts: Vec<&'p Poly>) -> Vec<Option<usize>> {
    parts
        .into_iter()
        .map(|p| {
            (!p.is_zero()).then(|| {
                polys.push(p);
                polys.len() - 1
            })
        })
        .collect()
}

/// Puts the solved system, the back substitution's entries, `|q̇_i|²` and the `extra`
/// polynomials into the body's one graph (so that they share subexpressions), binds all but
/// `extra`, and returns the roots of `extra` (emitted later by the caller, where it needs them).
pub(super) fn bind_system(
    b: &mut Body,
    mech: &Mechanics,
    plan: &Plan,
    extra: &[&Poly],
) -> (System, Vec<Id>) {
    let sol = plan.system(&mech.reduced);
    let n = sol.a.rows;
    let label = &plan.kept;
    let mut polys: Vec<&Poly> = Vec::new();
    let mut index = Vec::new();
    for i in 0..n {
        for j in 0..=i {
            if !sol.a.at(i, j).is_zero() {
                let parts = push_parts(&mut polys, sol.a_parts(i, j));
                index.push((i, j, parts));
            }
        }
    }
    let mut c_index = Vec::new();
    for i in 0..n {
        if !sol.c.at(i, 0).is_zero() {
            c_index.push((i, push_parts(&mut polys, sol.c_parts(i))));
        }
    }
    // The back substitution: μ, then A_k,kept and c_k row by row.
    let nz_c = polys.len();
    for (mu, a, c) in &sol.back {
        polys.push(mu);
        for (row, ct) in a.iter().zip(c) {
            polys.extend(row.iter().copied());
            polys.push(ct);
        }
    }
    // |q̇_i|² (ω_i² on a link written through ω), in the same graph as A and c so that a copy
    // inside c is computed once.
    let speeds: Vec<Poly> = (0..mech.links.len()).map(|i| mech.speed(i)).collect();
    let nz_b = polys.len();
    polys.extend(speeds.iter());
    let nz_v = polys.len();
    polys.extend(extra.iter().copied());
    let roots = b.roots(&polys);
    let entry = |b: &mut Body, parts: &[Option<usize>]| -> TokenStream {
        let vals: Vec<Option<TokenStream>> =
            parts.iter().map(|p| p.map(|k| b.expr(roots[k]))).collect();
        combine(b, &vals).unwrap_or_default()
    };
    let mut a: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
    for (i, j, parts) in &index {
        let e = entry(b, parts);
        let nm = format_ident!("_a{}_{}", label[*i], label[*j]);
        b.bind_named(&nm, e);
        a[*i][*j] = Some(quote!(#nm));
    }
    let mut c: Vec<Option<TokenStream>> = vec![None; n];
    for (i, parts) in &c_index {
        let e = entry(b, parts);
        let nm = format_ident!("_c{}", label[*i]);
        b.bind_named(&nm, e);
        c[*i] = Some(quote!(#nm));
    }
    let (inv_mu, back_a, back_c, k) = bind_back(b, &sol, plan, &roots, nz_c);
    debug_assert_eq!(k, nz_b);
    let speeds: Vec<Ident> = (0..mech.links.len())
        .map(|li| {
            let e = b.expr(roots[nz_b + li]);
            let nm = format_ident!("_v{}", li);
            b.bind_named(&nm, e);
            nm
        })
        .collect();
    (
        System {
            a,
            c,
            speeds,
            inv_mu,
            back_a,
            back_c,
        },
        roots[nz_v..].to_vec(),
    )
}

/// The back substitution's parts bound as locals: per eliminated block `1/μ` (`_inv_mu…`),
/// then its rows of `A_k,kept` and `c_k`, whose roots start at `roots[k]`; returns them and the
/// index after the last.
#[allow(clippy::type_complexity)]
fn bind_back(
    b: &mut Body,
    sol: &Solved,
    plan: &Plan,
    roots: &[Id],
    mut k: usize,
) -> (
    Vec<TokenStream>,
    Vec<Vec<Vec<Option<TokenStream>>>>,
    Vec<Vec<Option<TokenStream>>>,
    usize,
) {
    let label = &plan.kept;
    let (mut inv_mu, mut back_a, mut back_c) = (Vec::new(), Vec::new(), Vec::new());
    for (bi, (_, rows, cs)) in sol.back.iter().enumerate() {
        let e = b.reciprocal(roots[k]);
        let nm = format_ident!("_inv_mu{}", bi);
        b.bind_named(&nm, e);
        inv_mu.push(quote!(#nm));
        k += 1;
        let offset = plan.blocks[bi].offset;
        let (mut ba, mut bc) = (Vec::new(), Vec::new());
        for (t, (row, ct)) in rows.iter().zip(cs).enumerate() {
            let mut entries = Vec::new();
            for (r, p) in row.iter().enumerate() {
                entries.push((!p.is_zero()).then(|| {
                    let e = b.expr(roots[k]);
                    let nm = format_ident!("_a{}_{}", offset + t, label[r]);
                    b.bind_named(&nm, e);
                    quote!(#nm)
                }));
                k += 1;
            }
            ba.push(entries);
            bc.push((!ct.is_zero()).then(|| {
                let e = b.expr(roots[k]);
                let nm = format_ident!("_c{}", offset + t);
                b.bind_named(&nm, e);
                quote!(#nm)
            }));
            k += 1;
        }
        back_a.push(ba);
        back_c.push(bc);
    }
    (inv_mu, back_a, back_c, k)
}

/// The operations of the reduced system as `forward_dynamics` binds it (`A`, `c`, `|q̇_i|²`
/// and the locals they read, such as the tangential rates `ω_i`), counted by the builders: the
/// measure by which [`crate::mechanics::omega`] decides whether to write velocities through `ω`.
pub fn system_ops(m: &Checked, mech: &Mechanics) -> u32 {
    let names = Names::new(m);
    let ctx = EmitCtx::of(m.krate.clone(), mech);
    let mut b = Body::new(&names);
    let _ = bind_system(&mut b, mech, &Plan::full(&mech.reduced), &[]);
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

//! The checker's messages, through the whole pipeline.

/// The messages for a model body (parameters `m1`, `L1` and link `q1: S1` unless `body`
/// declares its own), or `None` when it is accepted.
fn errors(src: &str) -> Option<String> {
    let input = format!("::furuta_core; pub model M {{ {src} }}");
    let r = std::panic::catch_unwind(|| crate::derive(input.parse().unwrap()));
    match r.expect("no panic") {
        Ok(_) => None,
        Err(e) => Some(
            e.into_iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("\n"),
        ),
    }
}

#[test]
fn raw_identifiers_are_refused() {
    // Found by the never-panic fuzzing: a link `r#fn` made the emitter build the invalid
    // identifier `r#fn_1` and panic.
    let e =
        errors("parameters { m1: mass = 0.2 } links { r#fn: S1 } masses { tip: m1 at C * r#fn }")
            .expect("refused");
    assert!(e.contains("`r#fn` is a raw identifier"), "{e}");
    let e = errors(
        "parameters { r#type: mass = 0.2 } links { q1: S1 } masses { tip: r#type at C * q1 }",
    )
    .expect("refused");
    assert!(e.contains("`r#type` is a raw identifier"), "{e}");
}

#[test]
fn names_of_generated_locals_are_refused() {
    // The emitter's locals start with `_`; links' components are `<link>_<k>`, `d_…`, `dd_…`.
    for name in ["_k2", "_t0", "_a0_1", "q1_1", "d_q1_2", "dd_q1_1"] {
        let e = errors(&format!(
            "parameters {{ m1: mass = 0.2, {name}: real = 1.0 }} links {{ q1: S1 }} masses {{ tip: m1 at 2 * {name} * C * q1 }}"
        ))
        .unwrap_or_else(|| panic!("`{name}` accepted"));
        assert!(e.contains(&format!("`{name}` would collide")), "{e}");
    }
    // Links whose components would read as another link's velocities.
    for name in ["d_q", "dd_q"] {
        let e = errors(&format!(
            "parameters {{ m1: mass = 0.2 }} links {{ q: S2, {name}: S2 }} masses {{ tip: m1 at q + {name} }}"
        ))
        .unwrap_or_else(|| panic!("link `{name}` accepted"));
        assert!(e.contains(&format!("`{name}` would collide")), "{e}");
    }
    // Ordinary names pass, including ones that look like the emitter's numbered locals
    // (those carry a leading `_`): springs `k1`, dampers `c1`, and so on.
    for name in [
        "k", "c", "L2", "m3", "g1", "u1", "kappa", "d", "a", "l", "k2", "c0", "t0", "a0_1", "d1",
    ] {
        let src = format!(
            "parameters {{ m1: mass = 0.2, {name}: real = 1.0 }} links {{ q1: S1 }} masses {{ tip: m1 at 2 * {name} * C * q1 }}"
        );
        assert_eq!(errors(&src), None, "`{name}` refused");
    }
}

#[test]
fn literals_outside_f64_are_refused() {
    // Found by the never-panic fuzzing: `1e-2147483648` overflowed the exponent arithmetic
    // and `1e2147483647` would take unbounded time; `1e400` has an infinite `f64` literal.
    for lit in [
        "1e-2147483648",
        "1.5e-2147483648",
        "1e2147483647",
        "1e400",
        "1e-400",
    ] {
        let e = errors(&format!(
            "parameters {{ m1: mass = 0.2 }} links {{ q1: S1 }} masses {{ tip: m1 at {lit} * C * q1 }}"
        ))
        .unwrap_or_else(|| panic!("`{lit}` accepted"));
        assert!(e.contains(&format!("`{lit}`")) && e.contains("f64"), "{e}");
    }
    let ok = "parameters { m1: mass = 0.2 } links { q1: S1 } masses { tip: m1 at 1e-300 * 1e300 * C * q1 }";
    assert_eq!(errors(ok), None);
}

#[test]
fn derived_coefficients_outside_f64_are_refused() {
    // Found by the never-panic fuzzing: each literal fits `f64` but the kinetic energy's
    // coefficient (10⁻²⁰⁰)² does not; the emitter panicked on its literal.
    let e = errors(
        "parameters { m1: mass = 0.2 } links { q1: S1 } masses { tip: m1 at 1e-200 * C * q1 }",
    )
    .expect("refused");
    assert!(e.contains("coefficient of about 10^-400"), "{e}");
}

#[test]
fn an_unknown_manifold_or_reserved_name_causes_no_follow_on_errors() {
    let e = errors("parameters { m1: mass = 0.2 } links { q1: S3 } masses { tip: m1 at q1 } torques { u on q1 }")
        .expect("refused");
    assert_eq!(e.lines().count(), 1, "{e}");
    let e = errors("parameters { m1: mass = 0.2, C: real = 1 } links { q1: S1, S: S1 } masses { tip: m1 at C * q1 + C * S } torques { u on S }")
        .expect("refused");
    assert_eq!(e.lines().count(), 2, "{e}");
}

/// A model with the arm as a rigid body, parameters `m1`, `l1`, `J1`, `b`, `kt`, `Rm`, `g` and
/// links `q1: S1`, `q2: S2`, with `extra` sections appended.
fn rigid(arm: &str, extra: &str) -> Option<String> {
    errors(&format!(
        "parameters {{ m1: mass = 0.2, l1: length = 0.1, J1: inertia = 0.01, b: damping = 0.1, kt: motor_constant = 0.04, Rm: resistance = 8.0, g: real = 9.81 }} \
         links {{ q1: S1, q2: S2 }} \
         bodies {{ arm: {arm}, rod: m1 at C * q1 + l1 * q2 axis q2 inertia J1 }} {extra}"
    ))
}

const ARM: &str = "m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [0, J1, J1]";

#[test]
fn rigid_bodies_friction_and_motors_are_accepted() {
    assert_eq!(
        rigid(
            ARM,
            "gravity g; friction { b on q1, 2 * b on q2 } motors { V on q1 (kt = kt, km = kt, Rm = Rm) }"
        ),
        None
    );
}

#[test]
fn orientations_that_are_not_rotations_are_refused() {
    let cases = [
        (
            "m1 at l1 * C * q1 axes [C * q1, C * q1, e3] inertia [0, J1, J1]",
            "axis 1 · axis 2 = 0",
        ),
        (
            "m1 at l1 * C * q1 axes [C * q1, 2 * C * S * q1, e3] inertia [0, J1, J1]",
            "|axis 2|² = 1",
        ),
        (
            "m1 at l1 * C * q1 axes [C * S * q1, C * q1, e3] inertia [0, J1, J1]",
            "left-handed",
        ),
        // Unit on the manifold only through |q1| = 1: accepted.
        (
            "m1 at l1 * C * q1 axes [(e1^T * q1) * e1 + (e2^T * q1) * e2, C * S * q1, e3] inertia [0, J1, J1]",
            "",
        ),
        (
            "m1 at l1 * C * q1 axes [C * q1, C * S * q1] inertia [0, J1, J1]",
            "three axes",
        ),
        (
            "m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [J1, J1]",
            "three principal moments",
        ),
        (
            "m1 at l1 * C * q1 axes [q1, C * S * q1, e3] inertia [0, J1, J1]",
            "axis must be a vector of R³",
        ),
        (
            "m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [J1, 0, 0]",
            "triangle inequality",
        ),
        (
            "m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [0, J1, q1^T * q1]",
            "must depend on parameters only",
        ),
        (
            "m1 at l1 * e3 axes [e1, e2, e3] inertia [0, J1, J1]",
            "neither the centre of mass nor the axes",
        ),
    ];
    for (arm, want) in cases {
        match rigid(arm, "") {
            None => assert!(want.is_empty(), "{arm}: accepted"),
            Some(e) => {
                assert!(!want.is_empty() && e.contains(want), "{arm}: {e}");
                assert_eq!(e.lines().count(), 1, "{arm}: {e}");
            }
        }
    }
    let e = errors(
        "parameters { m: mass = 1, J: inertia = 0.1 } links { q: S2 } bodies { b: m at q axis 2 * q inertia J }",
    )
    .expect("refused");
    assert!(e.contains("not a unit vector on the manifold"), "{e}");
    // A body turning about its fixed centre of mass is fine.
    let ok = "parameters { m: mass = 1, J: inertia = 0.1 } links { q: S2 } bodies { b: m at 0 * e3 axis q inertia J }";
    assert_eq!(errors(ok), None);
}

#[test]
fn bad_friction_and_motors_are_refused() {
    let cases = [
        ("friction { b on q3 }", "not a declared link"),
        ("friction { b on q1, b on q1 }", "friction declared twice"),
        (
            "friction { q1^T * q1 on q1 }",
            "must depend on parameters only",
        ),
        (
            "motors { V on q2 (kt = kt, km = kt, Rm = Rm) }",
            "needs an S1 link",
        ),
        (
            "motors { V on q3 (kt = kt, km = kt, Rm = Rm) }",
            "not a declared link",
        ),
        (
            "motors { V on q1 (kt = kt, ke = kt, Rm = Rm) }",
            "unknown motor constant `ke`",
        ),
        (
            "motors { V on q1 (kt = kt, Rm = Rm) }",
            "needs its constant `km`",
        ),
        (
            "motors { V on q1 (kt = kt, kt = kt, km = kt, Rm = Rm) }",
            "given twice",
        ),
        (
            "motors { V on q1 (kt = kt, km = kt, Rm = g) }",
            "kind `resistance`",
        ),
        (
            "motors { V on q1 (kt = kt, km = kt, Rm = 2 * Rm) }",
            "kind `resistance`",
        ),
    ];
    for (extra, want) in cases {
        let e = rigid(ARM, extra).unwrap_or_else(|| panic!("{extra}: accepted"));
        assert!(e.contains(want), "{extra}: {e}");
        assert_eq!(e.lines().count(), 1, "{extra}: {e}");
    }
    let e = errors("parameters { m1: mass = 0.2, J: inertia = -1 } links { q1: S1 } masses { tip: m1 at C * q1 }")
        .expect("refused");
    assert!(e.contains("non-negative"), "{e}");
    let ok = "parameters { m1: mass = 0.2, J: inertia = 0, b: damping = 0 } links { q1: S1 } masses { tip: m1 at C * q1 } friction { b on q1 }";
    assert_eq!(errors(ok), None);
}

#[test]
fn definitions_are_inlined_in_order() {
    let base = "parameters { m1: mass = 0.2, L1: length = 0.3, J: inertia = 0.01, Rm: resistance = 8 } links { q1: S1, q2: S1 }";
    let ok = format!(
        "{base} definitions {{ a = C * q1, b = C * S * q1, r = (e1^T * q2) * b + (e2^T * q2) * e3 }} \
         masses {{ tip: m1 at L1 * a }} bodies {{ p: m1 at L1 * a + L1 * r axis r inertia J }}"
    );
    assert_eq!(errors(&ok), None);
    // The same model written out derives the same equations.
    let d = crate::derive(
        format!("::furuta_core; pub model M {{ {ok} }}")
            .parse()
            .unwrap(),
    )
    .expect("accepted");
    let e = crate::derive(
        format!(
            "::furuta_core; pub model M {{ {base} masses {{ tip: m1 at L1 * C * q1 }} \
             bodies {{ p: m1 at L1 * C * q1 + L1 * ((e1^T * q2) * C * S * q1 + (e2^T * q2) * e3) \
             axis (e1^T * q2) * C * S * q1 + (e2^T * q2) * e3 inertia J }} }}"
        )
        .parse()
        .unwrap(),
    )
    .expect("accepted");
    assert_eq!(d.text, e.text);
    let cases = [
        ("definitions { r = 2 * a, a = C * q1 } masses { tip: m1 at L1 * r }", "used before its definition"),
        ("definitions { a = C * q1, a = C * q2 } masses { tip: m1 at L1 * a }", "declared twice"),
        ("definitions { e = e1 } masses { tip: m1 at L1 * C * q1 + e }", "cannot infer the dimension of `e1`"),
        ("definitions { a = C * q1 + q1 } masses { tip: m1 at L1 * C * q1 }", "cannot add"),
        ("definitions { a = C * q1 } masses { tip: m1 at L1 * a } motors { V on q1 (kt = m1, km = m1, Rm = a) }", "kind `resistance`"),
        ("definitions { a = C * q1 } masses { tip: m1 at L1 * a } torques { u on a }", "not a declared link"),
    ];
    for (body, want) in cases {
        let e = errors(&format!("{base} {body}")).unwrap_or_else(|| panic!("{body}: accepted"));
        assert!(e.contains(want), "{body}: {e}");
        assert_eq!(
            e.lines().count(),
            if want == "declared twice" { 2 } else { 1 },
            "{body}: {e}"
        );
    }
}

/// The base model of the DSL-edge tests, with `item` written where `at` says.
fn with_item(params: &str, links: &str, rest: &str) -> Option<String> {
    errors(&format!(
        "parameters {{ m1: mass = 0.2, b: damping = 0.1, kt: motor_constant = 0.04, Rm: resistance = 8.0 {params} }} \
         links {{ {links} q1: S1 }} {rest}"
    ))
}

#[test]
fn only_doc_comments_are_accepted_on_items() {
    let masses = "masses { tip: m1 at C * q1 }";
    // A `#[cfg(any())]` on a parameter used to remove the field the generated code reads.
    let cases = [
        (", #[cfg(any())] L1: length = 0.3", "", masses.to_string()),
        ("", "#[inline] ", masses.to_string()),
        (
            "",
            "",
            "masses { #[allow(unused)] tip: m1 at C * q1 }".to_string(),
        ),
        (
            "",
            "",
            format!("{masses} torques {{ #[deprecated] u on q1 }}"),
        ),
        ("", "", format!("{masses} friction {{ #[x] b on q1 }}")),
        (
            "",
            "",
            format!("{masses} motors {{ #[x] V on q1 (kt = kt, km = kt, Rm = Rm) }}"),
        ),
        (
            "",
            "",
            format!("definitions {{ #[x] a = C * q1 }} {masses}"),
        ),
        (
            "",
            "",
            "bodies { #[x] rod: m1 at C * q1 axis e3 inertia b }".to_string(),
        ),
    ];
    for (params, links, rest) in &cases {
        let e = with_item(params, links, rest)
            .unwrap_or_else(|| panic!("{params}{links}{rest}: accepted"));
        assert!(e.contains("only doc comments may be written"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let documented =
        "parameters { /// The mass.\n m1: mass = 0.2, /// Damping.\n b: damping = 0.1 } \
        links { /// The arm.\n q1: S1 } definitions { /// Its direction.\n a = C * q1 } \
        masses { /// The tip.\n tip: m1 at a } friction { /// Bearing.\n b on q1 } \
        torques { /// The motor's torque.\n u on q1 }";
    assert_eq!(errors(documented), None);
}

#[test]
fn torque_docs_reach_the_metadata() {
    let d = crate::derive(
        "::furuta_core; pub model M { parameters { m1: mass = 0.2, kt: motor_constant = 0.04, Rm: resistance = 8.0 } \
         links { q1: S1 } masses { tip: m1 at C * q1 } \
         torques { /// Torque on the arm [N m].\n u on q1, v on q1 } \
         motors { /// Motor voltage [V].\n V on q1 (kt = kt, km = kt, Rm = Rm) } }"
            .parse()
            .unwrap(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let docs = syn::parse_file(&d.rust)
        .expect("valid Rust")
        .items
        .into_iter()
        .filter_map(|i| match i {
            syn::Item::Impl(i) => Some(i.items),
            _ => None,
        })
        .flatten()
        .find_map(|i| match i {
            syn::ImplItem::Const(c) if c.ident == "TORQUE_DOCS" => Some(c.expr),
            _ => None,
        })
        .expect("TORQUE_DOCS");
    let syn::Expr::Reference(r) = docs else {
        panic!("a reference to an array")
    };
    let syn::Expr::Array(a) = *r.expr else {
        panic!("an array")
    };
    let docs: Vec<String> = a
        .elems
        .iter()
        .map(|e| match e {
            syn::Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s),
                ..
            }) => s.value(),
            _ => panic!("a string"),
        })
        .collect();
    assert_eq!(docs, ["Torque on the arm [N m].", "", "Motor voltage [V]."]);
}

#[test]
fn number_suffixes_are_refused_alike_in_defaults_and_positions() {
    for (params, rest) in [
        (", L1: length = 0.3f32", "masses { tip: m1 at L1 * C * q1 }"),
        (", L1: length = 3u8", "masses { tip: m1 at L1 * C * q1 }"),
        ("", "masses { tip: m1 at 0.3f32 * C * q1 }"),
        ("", "masses { tip: m1 at 3u8 * C * q1 }"),
    ] {
        let e = with_item(params, "", rest).unwrap_or_else(|| panic!("{params} {rest}: accepted"));
        assert!(e.contains("number suffixes are not allowed"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    // Underscores are digit separators, the same in both places.
    let ok = "parameters { m1: mass = 0.2, L1: length = 1_000.0 } links { q1: S1 } masses { tip: m1 at 0.000_3 * L1 * C * q1 }";
    assert_eq!(errors(ok), None);
}

#[test]
fn an_unknown_name_in_the_hat_map_is_one_error() {
    let e = errors(
        "parameters { m1: mass = 0.2 } links { q1: S1 } masses { tip: m1 at S(q9) * e3 + C * q1 }",
    )
    .expect("refused");
    assert!(e.contains("unknown name `q9`"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn fixed_matrices_are_only_the_named_ones() {
    for f in super::FixedMatrix::ALL {
        assert_eq!(super::FixedMatrix::from_name(f.name()), Some(f));
        let m = super::lower::fixed(f);
        assert_eq!((m.rows, m.cols), f.shape(), "{f:?}");
    }
    for n in ["E", "R", "s", "CS", ""] {
        assert_eq!(super::FixedMatrix::from_name(n), None, "{n}");
    }
    // Each matrix's entries, from the DSL's definitions: C = [e1 e2], D = [0 e3], S q ⊥ q.
    let c = super::lower::fixed(super::FixedMatrix::C);
    let d = super::lower::fixed(super::FixedMatrix::D);
    let s = super::lower::fixed(super::FixedMatrix::S);
    let int = crate::symbolic::poly::Poly::int;
    assert_eq!(c.at(0, 0), &int(1));
    assert_eq!(c.at(1, 1), &int(1));
    assert_eq!(d.at(2, 1), &int(1));
    assert!(d.at(2, 0).is_zero() && d.at(0, 0).is_zero());
    let q = super::lower::link_symbols(&[super::Manifold::S1]);
    let qv = crate::symbolic::poly::PMat::column(
        q[0].q
            .iter()
            .map(|&x| crate::symbolic::poly::Poly::sym(x))
            .collect(),
    );
    assert!(s.mul(&qv).dot(&qv).is_zero(), "S q ⊥ q");
    assert!(!s.mul(&qv).is_zero());
}

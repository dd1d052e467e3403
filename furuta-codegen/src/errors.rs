//! Error collection and every user-facing message in one table.
//!
//! Stages push spanned errors into a [`Diagnostics`]; the pipeline stops between stages when any were
//! collected, so the user sees every mistake of a stage at once and no follow-on errors.

use crate::parse::ast::Extent;
use proc_macro2::Span;
use std::fmt::Display;

/// Collects errors.
#[derive(Default)]
pub struct Diagnostics {
    errors: Vec<syn::Error>,
}

impl Diagnostics {
    /// A new, empty collection.
    pub fn new() -> Self {
        Diagnostics::default()
    }

    /// Records an error at `span`.
    pub fn error(&mut self, span: Span, msg: impl Display) {
        self.errors.push(syn::Error::new(span, msg));
    }

    /// Records an error covering `extent` (from its first token to its last).
    pub fn error_at(&mut self, extent: Extent, msg: impl Display) {
        let mut first = proc_macro2::Punct::new('.', proc_macro2::Spacing::Alone);
        first.set_span(extent.first);
        let mut last = proc_macro2::Punct::new('.', proc_macro2::Spacing::Alone);
        last.set_span(extent.last);
        let tokens: proc_macro2::TokenStream = [first, last]
            .into_iter()
            .map(proc_macro2::TokenTree::Punct)
            .collect();
        self.errors.push(syn::Error::new_spanned(tokens, msg));
    }

    /// Records an already-built error.
    pub fn push(&mut self, e: syn::Error) {
        self.errors.push(e);
    }

    /// True when nothing was recorded.
    pub fn is_ok(&self) -> bool {
        self.errors.is_empty()
    }

    /// `Err` with all errors combined when any were recorded.
    pub fn check(&mut self) -> Result<(), syn::Error> {
        let mut it = std::mem::take(&mut self.errors).into_iter();
        match it.next() {
            None => Ok(()),
            Some(mut first) => {
                for e in it {
                    first.combine(e);
                }
                Err(first)
            }
        }
    }
}

/// The messages.
pub mod msg {
    use std::fmt::Display;

    /// What a scalar of the parameters is, in the messages about it.
    pub mod what {
        /// A point mass's or body's mass.
        pub const MASS: &str = "a mass";
        /// A body's principal or transverse moment.
        pub const MOMENT: &str = "a moment of inertia";
        /// A joint's friction coefficient.
        pub const DAMPING: &str = "a damping coefficient";
        /// A motor's `kt` or `km`.
        pub const MOTOR_CONSTANT: &str = "a motor constant";
        /// The gravity expression.
        pub const GRAVITY: &str = "gravity";
        /// The shape of a scalar.
        pub const SCALAR: &str = "a scalar";
    }

    /// The DSL's built-in names, for messages.
    pub const NAMES: &str = "C, D, S, I, e1, e2, e3";

    /// The message for: unknown name.
    pub fn unknown_name(n: impl Display) -> String {
        format!("unknown name `{n}`: not a declared parameter or link, nor one of {NAMES}")
    }
    /// The message for: unknown manifold.
    pub fn unknown_manifold(n: impl Display) -> String {
        format!("unknown manifold `{n}`: a link lives on `S1` or `S2`")
    }
    /// The message for: unknown kind.
    pub fn unknown_kind(n: impl Display) -> String {
        format!("unknown parameter kind `{n}`: expected `mass`, `length`, `real`, `inertia`, `damping`, `resistance` or `motor_constant`")
    }
    /// The message for: duplicate.
    pub fn duplicate(n: impl Display) -> String {
        format!("the name `{n}` is declared twice")
    }
    /// The message for: first declared.
    pub fn first_declared(n: impl Display) -> String {
        format!("`{n}` is first declared here")
    }
    /// The message for: reserved.
    pub fn reserved(n: impl Display) -> String {
        format!("`{n}` is reserved by the DSL and cannot name a parameter, link, mass, body, definition or input")
    }
    /// The message for: reserved pattern.
    pub fn reserved_pattern(n: impl Display) -> String {
        format!("`{n}` would collide with the generated code's local names (a leading `_`, or a link's components `<link>_<k>`, `d_<link>_<k>`, `dd_<link>_<k>`); pick another name")
    }
    /// The message for: raw name.
    pub fn raw_name(n: impl Display) -> String {
        format!("`{n}` is a raw identifier; the DSL's names are plain identifiers")
    }
    /// The message for: coefficient out of range.
    pub fn coefficient_out_of_range(log10: i64) -> String {
        format!("the derived equations need a coefficient of about 10^{log10}, outside the range of `f64` in which the generated code computes; rescale the model's numbers")
    }
    /// The message for: duplicate section.
    pub fn duplicate_section(n: impl Display) -> String {
        format!("the `{n}` section appears twice")
    }
    /// The message for: missing links.
    pub fn missing_links() -> &'static str {
        "a model needs a `links { … }` section with at least one link"
    }
    /// The message for: missing masses.
    pub fn missing_masses() -> &'static str {
        "a model needs at least one point mass or body: add a `masses { name: m at position }` or `bodies { … }` section"
    }
    /// The message for: nonpositive default.
    pub fn nonpositive_default(n: impl Display, kind: impl Display, v: f64) -> String {
        format!("the {kind} `{n}` must default to a positive finite value, not {v}")
    }
    /// The message for: negative default of a non-negative kind.
    pub fn negative_default(n: impl Display, kind: impl Display, v: f64) -> String {
        format!("the {kind} parameter `{n}` must default to a non-negative finite value, not {v}")
    }
    /// The message for: nonfinite default.
    pub fn nonfinite_default(n: impl Display, v: f64) -> String {
        format!("the parameter `{n}` must default to a finite value, not {v}")
    }
    /// The message for: add shapes.
    pub fn add_shapes(a: impl Display, b: impl Display) -> String {
        format!("cannot add or subtract {a} and {b}")
    }
    /// The message for: mul shapes.
    pub fn mul_shapes(a: impl Display, b: impl Display) -> String {
        format!("cannot multiply {a} by {b}: the inner dimensions differ")
    }
    /// The message for: cannot infer.
    pub fn cannot_infer(n: impl Display) -> String {
        format!("cannot infer the dimension of `{n}`: use it where its size is fixed, e.g. `{n}^T * q` with `q` a link")
    }
    /// The message for: basis out of range.
    pub fn basis_out_of_range(n: impl Display, dim: usize) -> String {
        let names: Vec<String> = (1..=dim).map(|i| format!("e{i}")).collect();
        format!(
            "`{n}` does not exist here: what it is combined with makes it a vector of R{}, whose basis is {}",
            super::sup(dim),
            names.join(", ")
        )
    }
    /// The message for: bad basis.
    pub fn bad_basis(n: impl Display) -> String {
        format!("`{n}` is not a basis vector: they are e1, e2, e3")
    }
    /// The message for: hat arg.
    pub fn hat_arg(shape: impl Display) -> String {
        format!("the hat map `S(v)` takes a vector of R³, not {shape}")
    }
    /// The message for: hat not function.
    pub fn hat_not_function(n: impl Display) -> String {
        format!("`{n}(…)` is not a function: only the hat map `S(v)` takes an argument")
    }
    /// The message for: position shape.
    pub fn position_shape(shape: impl Display) -> String {
        format!("a position must be a vector of R³, but this is {shape}")
    }
    /// The message for: not scalar.
    pub fn not_scalar(what: &str, shape: impl Display) -> String {
        format!("{what} must be a scalar, but this is {shape}")
    }
    /// The message for: depends on links.
    pub fn depends_on_links(what: &str) -> String {
        format!("{what} must depend on parameters only, not on links")
    }
    /// The message for: fixed mass.
    pub fn fixed_mass(n: impl Display) -> String {
        format!("the position of `{n}` depends on no link: a fixed mass adds nothing to the dynamics; remove it")
    }
    /// The message for: bad number.
    pub fn bad_number(t: impl Display) -> String {
        format!("`{t}` is not a number the DSL can read exactly: write decimal digits with an optional fraction and exponent, within the range of `f64`")
    }
    /// The message for: number out of range.
    pub fn number_out_of_range(t: impl Display) -> String {
        format!("`{t}` is outside the range of `f64`, in which the generated code computes")
    }
    /// The message for: torque on s2.
    pub fn torque_on_s2(t: impl Display, l: impl Display) -> String {
        format!("the torque `{t}` acts about the vertical axis and needs an S1 link, but `{l}` is on S2")
    }
    /// The message for: torque unknown link.
    pub fn torque_unknown_link(t: impl Display, l: impl Display) -> String {
        format!("the torque `{t}` acts on `{l}`, which is not a declared link")
    }
    /// The message for: massless link.
    pub fn massless_link(l: impl Display) -> String {
        format!("link `{l}` moves no mass: no mass's position depends on it, so the mass matrix is singular everywhere")
    }
    /// The message for: singular.
    pub fn singular(l: impl Display) -> String {
        format!("the mass matrix is singular at every configuration: some motion of link `{l}` (with the links before it) moves no mass (found at random configurations with the default parameters)")
    }
    /// The message for: an axis that is not a vector of R³.
    pub fn axis_shape(shape: impl Display) -> String {
        format!("a body's axis must be a vector of R³, but this is {shape}")
    }
    /// The message for: not three axes.
    pub fn axes_count(n: usize) -> String {
        format!("a body's orientation has three axes (the columns of its rotation matrix), not {n}")
    }
    /// The message for: not three moments.
    pub fn moments_count(n: usize) -> String {
        format!("a body has three principal moments of inertia, one per axis, not {n}")
    }
    /// The message for: axes not orthonormal.
    pub fn axes_not_orthonormal(body: impl Display, what: impl Display) -> String {
        format!("the axes of `{body}` are not a rotation: {what} does not hold on the manifold (it is not implied by the links' unit lengths); the axes must be orthonormal wherever the links are")
    }
    /// The message for: left-handed axes.
    pub fn axes_left_handed(body: impl Display) -> String {
        format!("the axes of `{body}` are orthonormal but left-handed (det = −1 on the manifold): negate one axis or swap two, so that the third is the cross product of the first two")
    }
    /// The message for: axis not unit.
    pub fn axis_not_unit(body: impl Display) -> String {
        format!("the axis of `{body}` is not a unit vector on the manifold (`|u|² = 1` is not implied by the links' unit lengths)")
    }
    /// The message for: triangle inequality.
    pub fn triangle_inequality(body: impl Display, k: usize) -> String {
        format!("the principal moments of `{body}` violate the triangle inequality with the default parameters: moment {k} exceeds the sum of the other two, which no rigid body has")
    }
    /// The message for: fixed body.
    pub fn fixed_body(n: impl Display) -> String {
        format!("neither the centre of mass nor the axes of `{n}` depend on a link: a fixed body adds nothing to the dynamics; remove it")
    }
    /// The message for: friction on an unknown link.
    pub fn friction_unknown_link(l: impl Display) -> String {
        format!("friction acts on the joint of `{l}`, which is not a declared link")
    }
    /// The message for: duplicate friction.
    pub fn duplicate_friction(l: impl Display) -> String {
        format!("the joint of `{l}` has friction declared twice; add the coefficients in one entry")
    }
    /// The message for: motor on s2.
    pub fn motor_on_s2(t: impl Display, l: impl Display) -> String {
        format!("the motor `{t}` turns about the vertical axis and needs an S1 link, but `{l}` is on S2")
    }
    /// The message for: motor on unknown link.
    pub fn motor_unknown_link(t: impl Display, l: impl Display) -> String {
        format!("the motor `{t}` drives `{l}`, which is not a declared link")
    }
    /// The message for: unknown motor constant.
    pub fn motor_unknown_constant(k: impl Display) -> String {
        format!("unknown motor constant `{k}`: a motor has `kt` (torque constant), `km` (back-EMF constant) and `Rm` (armature resistance)")
    }
    /// The message for: missing motor constant.
    pub fn motor_missing_constant(t: impl Display, k: &str) -> String {
        format!(
            "the motor `{t}` needs its constant `{k}`: write `({k} = …)` with `kt`, `km` and `Rm`"
        )
    }
    /// The message for: duplicate motor constant.
    pub fn motor_duplicate_constant(k: impl Display) -> String {
        format!("the motor constant `{k}` is given twice")
    }
    /// The message for: resistance not a parameter.
    pub fn motor_resistance() -> &'static str {
        "the armature resistance `Rm` must be a parameter of kind `resistance` (positive), since the motor's torque divides by it"
    }
    /// The message for: a definition used before it is defined.
    pub fn used_before_definition(n: impl Display) -> String {
        format!("`{n}` is used before its definition: definitions are read in order, so define it before the definitions that use it")
    }
    /// The message for: nonpositive mass.
    pub fn nonpositive_mass(n: impl Display) -> String {
        format!("the mass of `{n}` is not positive with the default parameters")
    }

    // ----- syntax (stage 1) -----

    /// The message for: a non-doc attribute on an item of the model.
    pub fn attribute_not_doc() -> &'static str {
        "only doc comments may be written on the items of a model (the parameters, links, masses, bodies, definitions, friction, motors and torques); other attributes would be dropped or change the generated code"
    }
    /// The message for: a number with a suffix.
    pub fn number_suffix(suffix: &str) -> String {
        format!("number suffixes are not allowed (`{suffix}`): the DSL reads every number exactly, and the generated code chooses its type")
    }
    /// The message for: a parameter's default that is not a number.
    pub fn default_not_number() -> &'static str {
        "a parameter's default must be a number"
    }
    /// The message for: a literal that is not a number in an expression.
    pub fn expected_number() -> &'static str {
        "expected a number"
    }
    /// The message for: the runtime path missing.
    pub fn expected_runtime_path() -> &'static str {
        "expected the runtime path followed by `;`"
    }
    /// The message for: no `model` keyword.
    pub fn expected_model() -> &'static str {
        "expected `model Name { … }`"
    }
    /// The message for: tokens after the model.
    pub fn tokens_after_model() -> &'static str {
        "unexpected tokens after the model; one model per `pendulum!`"
    }
    /// The message for: a mass without `at`.
    pub fn expected_mass_position() -> &'static str {
        "expected `at` and the mass's position"
    }
    /// The message for: a body without `at`.
    pub fn expected_body_position() -> &'static str {
        "expected `at` and the body's centre of mass"
    }
    /// The message for: a torque or motor without `on`.
    pub fn expected_link_after_on() -> &'static str {
        "expected `on` and a link name"
    }
    /// The message for: friction without `on`.
    pub fn expected_damped_link() -> &'static str {
        "expected `on` and the link whose joint is damped"
    }
    /// The message for: a body's axes without `[`.
    pub fn expected_axes() -> &'static str {
        "expected `[` and the three axes of the body"
    }
    /// The message for: a body's moments without `[`.
    pub fn expected_moments() -> &'static str {
        "expected `[` and the three principal moments of inertia"
    }
    /// The message for: axes without `inertia`.
    pub fn expected_frame_inertia() -> &'static str {
        "expected `inertia [Ja, Jb, Jc]` after the axes"
    }
    /// The message for: an axis without `inertia`.
    pub fn expected_axis_inertia() -> &'static str {
        "expected `inertia J` (the transverse moment) after the axis"
    }
    /// The message for: a body without axes.
    pub fn expected_rotation() -> &'static str {
        "expected `axes [a, b, c] inertia [Ja, Jb, Jc]` or `axis u inertia J` after the centre of mass (a body without rotational inertia is a point mass: declare it in `masses`)"
    }
    /// The message for: a definition without `=`.
    pub fn expected_definition() -> &'static str {
        "expected `=` and the definition's expression"
    }
    /// The message for: a motor without constants.
    pub fn expected_motor_constants() -> &'static str {
        "expected the motor's constants `(kt = …, km = …, Rm = …)` after the link"
    }
    /// The message for: division.
    pub fn division() -> &'static str {
        "division is not part of the position language; write the factor as a product (e.g. `0.5 * L2`)"
    }
    /// The message for: `^` without `T`.
    pub fn expected_transpose() -> &'static str {
        "expected `T` after `^` (transpose)"
    }
    /// The message for: an unclosed parenthesis.
    pub fn expected_close_paren() -> &'static str {
        "expected `)`"
    }
    /// The message for: no operand.
    pub fn expected_primary() -> &'static str {
        "expected a number, a name or `(`"
    }

    // ----- the pipeline -----

    /// The message for: a model the checker could not check, without a reported cause.
    pub fn not_checked() -> &'static str {
        "the model could not be checked"
    }
    /// The message for: mechanics that could not be derived, without a reported cause.
    pub fn not_derived() -> &'static str {
        "the mechanics could not be derived"
    }

    // The expansion limits (`crate::limits`): each message names its limit and why it exists.

    /// The message for: too many tokens.
    pub fn limit_tokens(limit: usize) -> String {
        format!("the model is longer than the expansion limit of {limit} tokens (a limit that keeps the compiler's time and memory bounded); split it into smaller models or use definitions")
    }
    /// The message for: groups nested too deeply.
    pub fn limit_nesting(limit: usize) -> String {
        format!("brackets nest more than {limit} levels deep here, beyond the expansion limit that keeps the compiler's recursion bounded; name inner parts with `definitions`")
    }
    /// The message for: too many signs in a row.
    pub fn limit_signs(limit: usize) -> String {
        format!("more than {limit} `-` signs in a row, beyond the expansion limit that keeps the compiler's recursion bounded; two signs cancel")
    }
    /// The message for: an expression nested too deeply.
    pub fn limit_depth(depth: usize, limit: usize) -> String {
        format!("this expression nests {depth} operations deep, beyond the expansion limit of {limit} that keeps the compiler's recursion bounded; name parts of it with `definitions`")
    }
    /// The message for: too many links.
    pub fn limit_links(n: usize, limit: usize) -> String {
        format!("the model declares {n} links, more than the expansion limit of {limit}: the derivation's time and memory grow like the cube of the chain's length")
    }
    /// The message for: the derivation's work budget is spent.
    pub fn limit_work(n: impl Display, limit: u64) -> String {
        format!("deriving `{n}` needs more than {limit} polynomial term operations (products and sums of terms), the expansion limit that keeps the compiler within seconds and a few hundred MB: the positions expand into too many terms; factor common parts out of sums, or use fewer links")
    }
}

/// Superscript digits for messages (`R²`, `R³`).
pub fn sup(n: usize) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            '9' => '⁹',
            o => o,
        })
        .collect()
}

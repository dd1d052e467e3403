//! Resource limits of expansion: a model whose expansion would take more than a few seconds or a
//! few hundred MB is refused with a spanned error that names the limit, instead of exhausting the
//! compiler.
//!
//! The limits are checked in the order the pipeline meets them:
//!
//! 1. on the macro's tokens, before parsing: their number ([`MAX_TOKENS`]), the nesting of
//!    brackets ([`MAX_NESTING`]) and runs of `-` ([`MAX_SIGNS`]), which bound the parser's
//!    recursion;
//! 2. on the parsed model: the depth of each expression ([`MAX_DEPTH`]), which bounds the
//!    recursion of the checker and the lowering, and the number of links ([`MAX_LINKS`]);
//! 3. during checking, derivation and emission: a budget of polynomial term operations
//!    ([`MAX_TERM_OPS`]), charged by every product (`|a|·|b|` for `a · b`) and every sum
//!    (`|a| + |b|`) of polynomials before it is computed, and by each level of the factoring
//!    into the expression graph (`|p|`); once spent, these operations return zero, the stage
//!    ends quickly, and the pipeline reports the limit instead of the stage's results.
//!
//! ```
//! let tokens: proc_macro2::TokenStream =
//!     format!("::furuta_core; model M {{ links {{ q: S1 }} masses {{ a: 1 at {}C * q{} }} }}",
//!         "(".repeat(40), ")".repeat(40)).parse().unwrap();
//! let e = furuta_codegen::derive(tokens).err().expect("refused");
//! assert!(e.to_string().contains("nest more than 32 levels"));
//! ```

use crate::errors::{msg, Diagnostics};
use crate::parse::ast::{BodyRotation, Expr, Model, Section};
use proc_macro2::{Span, TokenStream, TokenTree};
use std::cell::Cell;

/// The most tokens a `pendulum!` invocation may have (the largest shipped model, `lab`, has about 400).
pub const MAX_TOKENS: usize = 20_000;
/// The deepest nesting of `( … )`, `[ … ]` and `{ … }` (the shipped models nest at most 4 deep).
pub const MAX_NESTING: usize = 32;
/// The longest run of `-` signs (each is one level of the parser's recursion).
pub const MAX_SIGNS: usize = 16;
/// The deepest expression: the longest path of operations (`+`, `-`, `*`, `^T`, `S(…)`, a
/// parenthesis) from an expression's top to a name or number. A sum of `n` terms is `n − 1`
/// deep.
pub const MAX_DEPTH: usize = 256;
/// The most links of a chain: the benchmarks' chains go to 12. Expansion time grows faster than
/// the square of the length; deriving a chain of 12 links on S² took 23 s on a busy two-core
/// machine, one of 16 links 56 s (and 19 MB of Rust).
pub const MAX_LINKS: usize = 12;
/// The budget of polynomial term operations (term products and term copies of sums) for
/// checking, deriving and emitting one model: a few seconds of symbolic work (an operation
/// costs about 2.7 µs on a busy two-core machine, so 10⁷ took 27 s there). The shipped models
/// use 1.6·10³ to 6.1·10³, the benchmarks' chain of 12 links on S² 9.0·10⁵.
pub const MAX_TERM_OPS: u64 = 2_000_000;

/// Checks the macro's tokens: their number, the nesting of groups and the runs of `-` signs.
/// Iterative, so that no input can overflow the stack here.
#[allow(clippy::result_large_err)]
pub fn check_tokens(input: &TokenStream) -> Result<(), syn::Error> {
    let mut count = 0usize;
    let mut stack: Vec<(proc_macro2::token_stream::IntoIter, usize)> =
        vec![(input.clone().into_iter(), 0)];
    let mut signs = 0usize;
    while let Some((iter, _)) = stack.last_mut() {
        let Some(tt) = iter.next() else {
            stack.pop();
            signs = 0;
            continue;
        };
        count += 1;
        if count > MAX_TOKENS {
            return Err(syn::Error::new(tt.span(), msg::limit_tokens(MAX_TOKENS)));
        }
        match tt {
            TokenTree::Group(g) => {
                signs = 0;
                let depth = stack.len();
                if depth > MAX_NESTING {
                    return Err(syn::Error::new(g.span(), msg::limit_nesting(MAX_NESTING)));
                }
                stack.push((g.stream().into_iter(), depth));
            }
            TokenTree::Punct(p) if p.as_char() == '-' => {
                signs += 1;
                if signs > MAX_SIGNS {
                    return Err(syn::Error::new(p.span(), msg::limit_signs(MAX_SIGNS)));
                }
            }
            _ => signs = 0,
        }
    }
    Ok(())
}

/// Checks the parsed model: the depth of every expression and the number of links.
#[allow(clippy::result_large_err)]
pub fn check_model(model: &Model) -> Result<(), syn::Error> {
    let mut links: Vec<Span> = Vec::new();
    let mut exprs: Vec<&Expr> = Vec::new();
    for (_, section) in &model.sections {
        match section {
            Section::Links(ls) => links.extend(ls.iter().map(|l| l.name.span())),
            Section::Masses(ms) => {
                for m in ms {
                    exprs.extend([&m.mass, &m.position]);
                }
            }
            Section::Gravity(g) => exprs.push(g),
            Section::Bodies(bs) => {
                for b in bs {
                    exprs.extend([&b.mass, &b.position]);
                    match &b.rotation {
                        BodyRotation::Frame { axes, moments, .. } => {
                            exprs.extend(axes.iter().chain(moments));
                        }
                        BodyRotation::Axis { axis, moment, .. } => exprs.extend([axis, moment]),
                    }
                }
            }
            Section::Friction(fs) => exprs.extend(fs.iter().map(|f| &f.coefficient)),
            Section::Motors(ms) => {
                for m in ms {
                    exprs.extend(m.constants.iter().map(|(_, e)| e));
                }
            }
            Section::Definitions(ds) => exprs.extend(ds.iter().map(|d| &d.value)),
            Section::Parameters(_) | Section::Torques(_) => {}
        }
    }
    if links.len() > MAX_LINKS {
        return Err(syn::Error::new(
            links[MAX_LINKS],
            msg::limit_links(links.len(), MAX_LINKS),
        ));
    }
    for e in exprs {
        let d = depth(e);
        if d > MAX_DEPTH {
            let mut cx = Diagnostics::new();
            cx.error_at(e.extent(), msg::limit_depth(d, MAX_DEPTH));
            return cx.check();
        }
    }
    Ok(())
}

/// The depth of an expression (a name or a number is 0 deep), computed without recursion.
pub fn depth(e: &Expr) -> usize {
    let mut deepest = 0;
    let mut stack = vec![(e, 0usize)];
    while let Some((e, d)) = stack.pop() {
        deepest = deepest.max(d);
        match e {
            Expr::Number { .. } | Expr::Name(_) => {}
            Expr::Hat { arg, .. }
            | Expr::Paren { arg, .. }
            | Expr::Neg { arg, .. }
            | Expr::Transpose { arg, .. } => stack.push((arg, d + 1)),
            Expr::Binary { lhs, rhs, .. } => {
                stack.push((lhs, d + 1));
                stack.push((rhs, d + 1));
            }
        }
    }
    deepest
}

thread_local! {
    /// Products of polynomial terms left in this thread's budget; `None` outside a budgeted
    /// expansion (tools that use the symbolic engine directly are not limited).
    static BUDGET: Cell<Option<u64>> = const { Cell::new(None) };
    /// Whether a product was refused since the budget was set.
    static SPENT: Cell<bool> = const { Cell::new(false) };
}

/// A budget of polynomial term operations for the current thread, active while it lives.
pub struct Budget {
    previous: Option<u64>,
    previous_spent: bool,
}

impl Budget {
    /// Starts a budget of `ops` term operations (the pipeline uses [`MAX_TERM_OPS`]).
    pub fn start(ops: u64) -> Budget {
        Budget {
            previous: BUDGET.with(|b| b.replace(Some(ops))),
            previous_spent: SPENT.with(|s| s.replace(false)),
        }
    }

    /// True when a product was refused: the results computed since are not to be used.
    pub fn spent(&self) -> bool {
        SPENT.with(Cell::get)
    }

    /// Term operations used so far out of `ops`.
    pub fn used(&self, ops: u64) -> u64 {
        ops - BUDGET.with(Cell::get).unwrap_or(ops)
    }
}

impl Drop for Budget {
    fn drop(&mut self) {
        BUDGET.with(|b| b.set(self.previous));
        SPENT.with(|s| s.set(self.previous_spent));
    }
}

/// Charges `ops` term operations to the current budget; false (and the budget marked spent)
/// when they do not fit, in which case the caller returns a zero result instead of computing.
pub fn charge(ops: u64) -> bool {
    BUDGET.with(|b| match b.get() {
        None => true,
        Some(_) if SPENT.with(Cell::get) => false,
        Some(left) if ops <= left => {
            b.set(Some(left - ops));
            true
        }
        Some(_) => {
            SPENT.with(|s| s.set(true));
            false
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expand::{derive, derive_within};

    fn tokens(text: &str) -> TokenStream {
        text.parse().expect("tokens")
    }

    /// The error's message and the line and column where it starts.
    fn refusal(text: &str) -> (String, usize, usize) {
        let e = derive(tokens(text)).err().expect("refused");
        let start = e.span().start();
        (e.to_string(), start.line, start.column)
    }

    const CONVENTIONAL: &str = "::furuta_core; pub model Conventional {
        parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
        links { q1: S1, q2: S1 }
        masses { arm_tip: m1 at L1 * C * q1,
                 pendulum_tip: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2) }
        gravity g;
        torques { u on q1 }
    }";

    #[test]
    fn the_shipped_kind_of_model_is_far_inside_every_limit() {
        let t = tokens(CONVENTIONAL);
        assert!(check_tokens(&t).is_ok());
        let d = derive(t).expect("derives");
        assert!(d.work > 0 && d.work < MAX_TERM_OPS / 100, "{}", d.work);
    }

    #[test]
    fn token_count() {
        // One parameter per line, 6 tokens each (`pN : real = 1.0 ,`) after the 2 of the
        // runtime path: the first token past the limit is on line 2 + (MAX_TOKENS - 2 - 4) / 6
        // (`model`, `M` and the two groups come before the parameters; groups count as tokens).
        let n = MAX_TOKENS / 6 + 10;
        let params: String = (0..n).map(|i| format!("p{i}: real = 1.0,\n")).collect();
        let text = format!("::furuta_core;\nmodel M {{ parameters {{\n{params}}} links {{ q: S1 }} masses {{ a: 1 at C * q }} }}");
        let (m, line, _) = refusal(&text);
        assert!(m.contains("limit of 20000 tokens"), "{m}");
        // Tokens before the first parameter: `:: furuta_core ;` (4), `model M {…}` (3),
        // `parameters {…}` (2) = 9; then 6 per parameter, parameter i on line i + 3.
        let past = MAX_TOKENS + 1 - 9; // the offending token's rank among the parameters' tokens
        assert_eq!(line, (past - 1) / 6 + 3);
        // At the limit exactly, the token check passes.
        let exact: TokenStream = std::iter::repeat_n(tokens("x"), MAX_TOKENS).collect();
        assert!(check_tokens(&exact).is_ok());
        let over: TokenStream = std::iter::repeat_n(tokens("x"), MAX_TOKENS + 1).collect();
        assert!(check_tokens(&over).is_err());
    }

    #[test]
    fn nesting() {
        let nest = |n: usize| format!("{}x{}", "(".repeat(n), ")".repeat(n));
        assert!(check_tokens(&tokens(&nest(MAX_NESTING))).is_ok());
        let e = check_tokens(&tokens(&nest(MAX_NESTING + 1))).unwrap_err();
        assert!(e.to_string().contains("nest more than 32 levels"), "{e}");
        // The innermost group, which starts after the 32 open parentheses before it.
        assert_eq!(e.span().start().column, MAX_NESTING);
        // Through the pipeline, in a position: `model M { masses { … } }` adds two levels.
        let text = format!(
            "::furuta_core; model M {{ links {{ q: S1 }} masses {{ a: 1 at {} C * q {} }} }}",
            "(".repeat(MAX_NESTING - 1),
            ")".repeat(MAX_NESTING - 1)
        );
        let (m, line, column) = refusal(&text);
        assert!(m.contains("nest more than 32 levels"), "{m}");
        // The model's braces and the section's are levels 1 and 2: the 31st parenthesis is level 33.
        let opening = text.find("((").unwrap() + MAX_NESTING - 2;
        assert_eq!((line, column), (1, opening));
    }

    #[test]
    fn signs() {
        let run = |n: usize| format!("{}x", "- ".repeat(n));
        assert!(check_tokens(&tokens(&run(MAX_SIGNS))).is_ok());
        let e = check_tokens(&tokens(&run(MAX_SIGNS + 1))).unwrap_err();
        assert!(e.to_string().contains("more than 16 `-` signs"), "{e}");
        assert_eq!(e.span().start().column, 2 * MAX_SIGNS);
        // A sign per term of a difference is no run.
        assert!(check_tokens(&tokens(&"x - ".repeat(100).to_string())).is_ok());
    }

    #[test]
    fn expression_depth() {
        // A sum of n terms is n - 1 deep; `L * C * q` adds 2 for each term past the first.
        let model = |n: usize| {
            let sum = vec!["L * C * q"; n].join(" + ");
            format!(
                "::furuta_core; model M {{ parameters {{ L: length = 1.0 }} links {{ q: S1 }} masses {{ a: 1 at {sum} }} }}"
            )
        };
        let parsed = |n: usize| crate::parse::parse_model(tokens(&model(n))).expect("parses");
        // Depth of `t + t + … + t` (n terms, each 2 deep): n - 1 additions above the last term.
        assert_eq!(
            depth(positions(&parsed(10))[0]),
            10 - 1 + 2,
            "n - 1 sums above a product of 3 factors"
        );
        let n = MAX_DEPTH - 2 + 1; // depth MAX_DEPTH exactly
        assert!(check_model(&parsed(n)).is_ok());
        let (m, line, column) = refusal(&model(n + 1));
        assert!(
            m.contains(&format!("nests {} operations deep", MAX_DEPTH + 1)),
            "{m}"
        );
        // The error covers the position from its first token.
        let first = model(n + 1).find(" at ").unwrap() + 4;
        assert_eq!((line, column), (1, first));
    }

    fn positions(m: &Model) -> Vec<&Expr> {
        m.sections
            .iter()
            .filter_map(|(_, s)| match s {
                Section::Masses(ms) => Some(ms.iter().map(|a| &a.position)),
                _ => None,
            })
            .flatten()
            .collect()
    }

    #[test]
    fn links() {
        let model = |n: usize| {
            let links: Vec<String> = (1..=n).map(|k| format!("q{k}: S1")).collect();
            let sum: Vec<String> = (1..=n).map(|k| format!("C * q{k}")).collect();
            format!(
                "::furuta_core; model M {{ links {{ {} }} masses {{ a: 1 at {} }} }}",
                links.join(", "),
                sum.join(" + ")
            )
        };
        let parsed = crate::parse::parse_model(tokens(&model(MAX_LINKS))).expect("parses");
        assert!(check_model(&parsed).is_ok());
        let text = model(MAX_LINKS + 1);
        let (m, line, column) = refusal(&text);
        assert!(
            m.contains("declares 13 links, more than the expansion limit of 12"),
            "{m}"
        );
        assert_eq!((line, column), (1, text.find("q13").unwrap()));
    }

    #[test]
    fn work_budget_is_exact() {
        let work = derive(tokens(CONVENTIONAL)).expect("derives").work;
        let d = derive_within(tokens(CONVENTIONAL), work).expect("fits exactly");
        assert_eq!(d.work, work);
        let text = CONVENTIONAL;
        let e = derive_within(tokens(text), work - 1)
            .err()
            .expect("one product short");
        let m = e.to_string();
        assert!(
            m.contains(&format!(
                "deriving `Conventional` needs more than {} polynomial term operations",
                work - 1
            )),
            "{m}"
        );
        // At the model's name.
        let start = e.span().start();
        let name = text.find("Conventional").unwrap();
        assert_eq!((start.line, start.column), (1, name));
        // A short budget is refused at every stage without panicking.
        for b in [0, 1, work / 10, work / 2] {
            assert!(derive_within(tokens(text), b).is_err());
        }
        // The budget is the pipeline's only: it is gone after it.
        assert!(charge(u64::MAX));
    }

    #[test]
    fn a_blow_up_is_refused_at_once() {
        // d4 = (p1 + … + p30)^4 has C(33, 4) = 40920 terms; d4 * d4 would need 40920² ≈ 1.7·10⁹
        // term products, beyond the budget, and is refused before it starts. The work before it
        // is about 30² + 465·30 + 4960·30 ≈ 1.65·10⁵ products (and the sums of `d1`).
        let params: Vec<String> = (1..=30).map(|k| format!("p{k}: real = 1.0")).collect();
        let sum: Vec<String> = (1..=30).map(|k| format!("p{k}")).collect();
        let text = format!(
            "::furuta_core; model Big {{ parameters {{ {} }} links {{ q: S1 }}
             definitions {{ d1 = {}, d2 = d1 * d1, d3 = d2 * d1, d4 = d3 * d1 }}
             masses {{ a: 1 at d4 * d4 * C * q }} }}",
            params.join(", "),
            sum.join(" + ")
        );
        let (m, _, _) = refusal(&text);
        assert!(m.contains("deriving `Big` needs more than"), "{m}");
        assert!(m.contains("polynomial term operations"), "{m}");
    }
}

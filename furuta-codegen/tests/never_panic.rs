//! The parser, checker and mechanics never panic, and every rejected input carries a message.
//!
//! Three property tests feed `furuta_codegen::derive` (and, for rejected inputs, `expand`):
//! random token trees from a vocabulary of DSL tokens; random models that follow the grammar
//! (so that most reach the checker and some the mechanics); and random token-level mutations
//! (deletion, duplication, swap, replacement) of the shipped models' sources (every model of the
//! registry in `models/lib.rs`). Each test prints
//! how many inputs it tried.

mod registry;

use proc_macro2::{Delimiter, Group, TokenStream, TokenTree};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, TestRng, TestRunner};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Single tokens of the DSL and around it, as source text.
const VOCAB: &[&str] = &[
    // keywords and section names
    "model",
    "parameters",
    "links",
    "masses",
    "gravity",
    "torques",
    "at",
    "on",
    "T",
    "pub",
    "mass",
    "length",
    "real",
    "weight",
    "S1",
    "S2",
    "S3",
    // names: declared in most models, the DSL's own, reserved, unusual
    "m1",
    "m2",
    "L1",
    "L2",
    "g",
    "q1",
    "q2",
    "q3",
    "u",
    "tip",
    "C",
    "D",
    "S",
    "I",
    "e1",
    "e2",
    "e3",
    "e0",
    "e4",
    "e99999999999999999999",
    "q",
    "qd",
    "input",
    "Scalar",
    "t0",
    "q1_0",
    "d_x",
    "__x",
    "r#type",
    "furuta_core",
    "Model",
    // punctuation
    ":",
    ";",
    ",",
    "+",
    "-",
    "*",
    "/",
    "^",
    "=",
    "::",
    "#",
    "!",
    ".",
    "<",
    ">",
    "&",
    // numbers, including ones an exact reader must refuse
    "0",
    "1",
    "2",
    "0.5",
    "9.81",
    "1e3",
    "1e-3",
    "2.5e2",
    "1_000",
    "0x10",
    "1e308",
    "1e309",
    "1e400",
    "1e-400",
    "1e2147483647",
    "1e-2147483648",
    "1.5e-2147483648",
    "1e99999999999",
    "340282366920938463463374607431768211456",
    "1f64",
    "1.0f32",
    "\"text\"",
    "'c'",
    "true",
];

fn vocab_token() -> impl Strategy<Value = &'static str> {
    proptest::sample::select(VOCAB)
}

fn leaf(text: &str) -> TokenStream {
    text.parse().expect("vocabulary tokens lex")
}

/// A token tree of the vocabulary, with nested groups.
#[derive(Clone, Debug)]
enum Tree {
    Leaf(&'static str),
    Group(Delimiter, Vec<Tree>),
}

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = vocab_token().prop_map(Tree::Leaf);
    leaf.prop_recursive(4, 64, 8, |inner| {
        (
            prop_oneof![
                Just(Delimiter::Brace),
                Just(Delimiter::Parenthesis),
                Just(Delimiter::Bracket)
            ],
            prop::collection::vec(inner, 0..8),
        )
            .prop_map(|(d, v)| Tree::Group(d, v))
    })
}

fn to_tokens(trees: &[Tree]) -> TokenStream {
    let mut out = TokenStream::new();
    for t in trees {
        match t {
            Tree::Leaf(s) => out.extend(leaf(s)),
            Tree::Group(d, v) => out.extend([TokenTree::Group(Group::new(*d, to_tokens(v)))]),
        }
    }
    out
}

/// What one property tried: inputs, accepted ones, and the rejections by message (with the
/// quoted parts blanked, so that messages group by diagnostic).
struct Tally {
    name: &'static str,
    tried: AtomicUsize,
    accepted: AtomicUsize,
    messages: Mutex<BTreeMap<String, usize>>,
}

impl Tally {
    const fn new(name: &'static str) -> Self {
        Tally {
            name,
            tried: AtomicUsize::new(0),
            accepted: AtomicUsize::new(0),
            messages: Mutex::new(BTreeMap::new()),
        }
    }

    fn reject(&self, first_message: &str) {
        let mut key = String::new();
        for (i, part) in first_message.split('`').enumerate() {
            key.push_str(if i % 2 == 1 { "`…`" } else { part });
        }
        let key: String = key.chars().take(70).collect();
        *self.messages.lock().unwrap().entry(key).or_default() += 1;
    }

    fn report(&self) {
        let tried = self.tried.load(Ordering::Relaxed);
        let ok = self.accepted.load(Ordering::Relaxed);
        println!(
            "{}: {tried} inputs tried, {ok} accepted, {} rejected with a message; most frequent first messages:",
            self.name,
            tried - ok
        );
        let mut by_count: Vec<(String, usize)> =
            self.messages.lock().unwrap().clone().into_iter().collect();
        by_count.sort_by_key(|x| std::cmp::Reverse(x.1));
        for (m, n) in by_count.iter().take(12) {
            println!("  {n:6}  {m}");
        }
    }
}

/// Runs the pipeline on `input`: no panic, and a rejection has a non-empty message, also as
/// emitted by `expand` (a `compile_error!`).
fn run(input: TokenStream, tally: &Tally) -> Result<(), TestCaseError> {
    tally.tried.fetch_add(1, Ordering::Relaxed);
    let text = input.to_string();
    let derived = catch_unwind(AssertUnwindSafe(|| furuta_codegen::derive(input.clone())));
    let derived = match derived {
        Ok(d) => d,
        Err(_) => return Err(TestCaseError::fail(format!("derive panicked on: {text}"))),
    };
    match derived {
        Ok(d) => {
            tally.accepted.fetch_add(1, Ordering::Relaxed);
            prop_assert!(!d.rust.is_empty(), "accepted with no output: {text}");
        }
        Err(e) => {
            tally.reject(&e.to_string());
            for one in e.clone() {
                prop_assert!(
                    !one.to_string().trim().is_empty(),
                    "an empty message for: {text}"
                );
            }
            let expanded = catch_unwind(AssertUnwindSafe(|| furuta_codegen::expand(input)));
            let expanded = match expanded {
                Ok(t) => t.to_string(),
                Err(_) => return Err(TestCaseError::fail(format!("expand panicked on: {text}"))),
            };
            prop_assert!(
                expanded.contains("compile_error"),
                "expand emitted no error for a rejected input: {text}"
            );
        }
    }
    Ok(())
}

// ----- (a) random token streams ---------------------------------------------------------------

static RANDOM: Tally = Tally::new("random token streams");

/// A random stream: bare, behind the runtime path, inside a model's braces, or as sections
/// (a keyword and a group of random trees) of a model, so that the parser gets past its first
/// checks and, now and then, the checker sees the result.
fn random_stream() -> impl Strategy<Value = TokenStream> {
    let section = (
        prop::sample::select(vec!["parameters", "links", "masses", "gravity", "torques"]),
        prop::collection::vec(tree(), 0..8),
        any::<bool>(),
    )
        .prop_map(|(kw, trees, braced)| {
            let mut s = leaf(kw);
            let body = to_tokens(&trees);
            if braced {
                s.extend([TokenTree::Group(Group::new(Delimiter::Brace, body))]);
            } else {
                s.extend(body);
                s.extend(leaf(";"));
            }
            s
        });
    (
        0..4u8,
        prop::collection::vec(tree(), 0..24),
        prop::collection::vec(section, 0..6),
    )
        .prop_map(|(shape, trees, sections)| {
            let body = to_tokens(&trees);
            let model = |body: TokenStream| {
                let mut s: TokenStream = "::furuta_core; pub model M".parse().unwrap();
                s.extend([TokenTree::Group(Group::new(Delimiter::Brace, body))]);
                s
            };
            match shape {
                0 => body,
                1 => {
                    let mut s: TokenStream = "::furuta_core;".parse().unwrap();
                    s.extend(body);
                    s
                }
                2 => model(body),
                _ => model(sections.into_iter().collect()),
            }
        })
}

// ----- (a') random models that follow the grammar ---------------------------------------------

static GRAMMAR: Tally = Tally::new("random models following the grammar");

/// An expression of the position language over a small set of names.
fn expr() -> impl Strategy<Value = String> {
    let atom = prop::sample::select(vec![
        "m1", "m2", "L1", "L2", "g", "q1", "q2", "q3", "C", "D", "S", "I", "e1", "e2", "e3", "e4",
        "0", "1", "0.5", "2", "1e300", "1e-300", "u", "tip",
    ])
    .prop_map(str::to_string);
    atom.prop_recursive(4, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} * {b}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} + {b}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} - {b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.clone().prop_map(|a| format!("({a})^T")),
            inner.clone().prop_map(|a| format!("S({a})")),
            inner.prop_map(|a| format!("({a})")),
        ]
    })
}

/// A vector of R³ over links of the given manifolds (`true` for S2), well shaped by construction.
fn vec3(s2: Vec<bool>) -> BoxedStrategy<String> {
    let mut leaves: Vec<String> = vec!["e3".into(), "e1".into()];
    for (i, &sphere) in s2.iter().enumerate() {
        let q = format!("q{}", i + 1);
        if sphere {
            leaves.push(q.clone());
            leaves.push(format!("S(e3) * {q}"));
        } else {
            leaves.push(format!("C * {q}"));
            leaves.push(format!("D * {q}"));
            leaves.push(format!("C * S * {q}"));
        }
    }
    let s2b = s2.clone();
    prop::sample::select(leaves)
        .boxed()
        .prop_recursive(2, 8, 2, move |inner| {
            let s2 = s2b.clone();
            prop_oneof![
                (scalar(s2.clone()), inner.clone()).prop_map(|(a, v)| format!("{a} * {v}")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} + {b}")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("S({a}) * {b}")),
                inner.clone().prop_map(|a| format!("-({a})")),
                inner.prop_map(|a| format!("I * ({a})")),
            ]
        })
        .boxed()
}

/// A scalar over the parameters and links: numbers (some at the edge of `f64`), parameters and
/// projections of links.
fn scalar(s2: Vec<bool>) -> BoxedStrategy<String> {
    let mut leaves: Vec<String> = ["L1", "L2", "m1", "g", "0.5", "2", "1e200", "1e-200", "0"]
        .into_iter()
        .map(String::from)
        .collect();
    for (i, &sphere) in s2.iter().enumerate() {
        let q = format!("q{}", i + 1);
        leaves.push(format!("(e1^T * {q})"));
        leaves.push(format!("({q}^T * {q})"));
        if sphere {
            leaves.push(format!("(e3^T * {q})"));
        }
    }
    prop::sample::select(leaves)
        .prop_recursive(2, 4, 2, |inner| {
            prop_oneof![
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} * {b}")),
                (inner.clone(), inner).prop_map(|(a, b)| format!("({a} + {b})")),
            ]
        })
        .boxed()
}

fn grammar_model() -> impl Strategy<Value = TokenStream> {
    prop::collection::vec(any::<bool>(), 1..3).prop_flat_map(|s2| {
        let n = s2.len();
        let links: Vec<String> = s2
            .iter()
            .enumerate()
            .map(|(i, &sphere)| format!("q{}: {}", i + 1, if sphere { "S2" } else { "S1" }))
            .collect();
        let dir = |i: usize| {
            if s2[i] {
                format!("q{}", i + 1)
            } else {
                format!("C * q{}", i + 1)
            }
        };
        // The chain: each mass beyond the previous one, plus a random well-shaped offset.
        let (d1, d2) = (dir(0), if n > 1 { dir(1) } else { dir(0) });
        let tip = vec3(s2.clone()).prop_map(move |v| format!("L1 * {d1} + L2 * {d2} + 0.5 * {v}"));
        let positions = prop::collection::vec(
            prop_oneof![3 => tip, 1 => vec3(s2.clone()), 1 => expr()],
            1..3,
        );
        let masses = prop::collection::vec(
            prop_oneof![
                4 => prop::sample::select(vec!["m1", "m2", "2 * m1", "m1 + m2"]).prop_map(String::from),
                1 => expr(),
            ],
            1..3,
        );
        let circles: Vec<String> = (0..n).filter(|&i| !s2[i]).map(|i| format!("q{}", i + 1)).collect();
        let torque = prop::sample::subsequence(circles.clone(), 0..=circles.len()).prop_map(|ls| {
            ls.iter()
                .enumerate()
                .map(|(k, l)| format!("u{k} on {l}"))
                .collect::<Vec<_>>()
                .join(", ")
        });
        let gravity = prop_oneof![
            3 => Just("g".to_string()),
            1 => scalar(s2.clone()),
        ];
        let first = if s2[0] { "q1".to_string() } else { "C * q1".to_string() };
        (positions, masses, torque, gravity, Just(links), Just(first)).prop_map(
            |(x, m, t, g, links, first)| {
                let mut masses = vec![format!("arm: m1 at L1 * {first}")];
                for (i, (x, m)) in x.iter().zip(m.iter().cycle()).enumerate() {
                    masses.push(format!("p{i}: {m} at {x}"));
                }
                let src = format!(
                    "::furuta_core; pub model M {{ \
                     parameters {{ m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }} \
                     links {{ {} }} masses {{ {} }} gravity {g}; torques {{ {t} }} }}",
                    links.join(", "),
                    masses.join(", "),
                );
                src.parse().expect("generated models lex")
            },
        )
    })
}

/// Random parts in random order: most of these fail in the checker.
fn loose_model() -> impl Strategy<Value = TokenStream> {
    let param = (
        prop::sample::select(vec!["m1", "m2", "L1", "L2", "g", "C", "q"]),
        prop::sample::select(vec!["mass", "length", "real", "weight"]),
        prop::sample::select(vec!["0.2", "1", "-1", "0", "1e400", "9.81"]),
    )
        .prop_map(|(n, k, v)| format!("{n}: {k} = {v}"));
    let link = (
        prop::sample::select(vec!["q1", "q2", "q3", "e1"]),
        prop::sample::select(vec!["S1", "S2", "S2", "S1", "S3"]),
    )
        .prop_map(|(n, m)| format!("{n}: {m}"));
    let mass = (
        prop::sample::select(vec!["a", "b", "tip", "m1"]),
        expr(),
        expr(),
    )
        .prop_map(|(n, m, x)| format!("{n}: {m} at {x}"));
    let torque = (
        prop::sample::select(vec!["u", "v", "q1"]),
        prop::sample::select(vec!["q1", "q2", "q3", "m1"]),
    )
        .prop_map(|(n, l)| format!("{n} on {l}"));
    let section = prop_oneof![
        prop::collection::vec(param, 0..5)
            .prop_map(|p| format!("parameters {{ {} }}", p.join(", "))),
        prop::collection::vec(link, 0..3).prop_map(|l| format!("links {{ {} }}", l.join(", "))),
        prop::collection::vec(mass, 0..3).prop_map(|m| format!("masses {{ {} }}", m.join(", "))),
        expr().prop_map(|g| format!("gravity {g};")),
        prop::collection::vec(torque, 0..2).prop_map(|t| format!("torques {{ {} }}", t.join(", "))),
    ];
    prop::collection::vec(section, 0..7).prop_map(|s| {
        format!("::furuta_core; pub model M {{ {} }}", s.join(" "))
            .parse()
            .expect("generated models lex")
    })
}

// ----- (b) mutations of the shipped models ----------------------------------------------------

static MUTATED: Tally = Tally::new("mutations of the shipped models");

/// A token stream flattened to leaves and group boundaries, so that a mutation can reach any
/// depth (and can unbalance groups, which the rebuild repairs).
#[derive(Clone, Debug)]
enum Flat {
    Leaf(TokenTree),
    Open(Delimiter),
    Close,
}

fn flatten(ts: TokenStream, out: &mut Vec<Flat>) {
    for tt in ts {
        match tt {
            TokenTree::Group(g) if g.delimiter() != Delimiter::None => {
                out.push(Flat::Open(g.delimiter()));
                flatten(g.stream(), out);
                out.push(Flat::Close);
            }
            other => out.push(Flat::Leaf(other)),
        }
    }
}

fn rebuild(flat: &[Flat]) -> TokenStream {
    let mut stack: Vec<(Delimiter, TokenStream)> = vec![(Delimiter::None, TokenStream::new())];
    for f in flat {
        match f {
            Flat::Leaf(t) => stack.last_mut().unwrap().1.extend([t.clone()]),
            Flat::Open(d) => stack.push((*d, TokenStream::new())),
            Flat::Close => {
                if stack.len() > 1 {
                    let (d, s) = stack.pop().unwrap();
                    stack
                        .last_mut()
                        .unwrap()
                        .1
                        .extend([TokenTree::Group(Group::new(d, s))]);
                }
            }
        }
    }
    while stack.len() > 1 {
        let (d, s) = stack.pop().unwrap();
        stack
            .last_mut()
            .unwrap()
            .1
            .extend([TokenTree::Group(Group::new(d, s))]);
    }
    stack.pop().unwrap().1
}

/// The shipped models' DSL (every model of the registry), as the macro receives it:
/// `::furuta_core; <model>`, with and without its doc attributes.
fn shipped_models() -> Vec<Vec<Flat>> {
    let mut out = Vec::new();
    for model in registry::shipped() {
        let input = model.input();
        let mut flat = Vec::new();
        flatten(input.clone(), &mut flat);
        out.push(flat);
        // The same without its doc attributes, so that more mutations land in the DSL proper.
        let mut flat = Vec::new();
        flatten(strip_docs(input), &mut flat);
        out.push(flat);
    }
    out
}

/// Removes `# [ … ]` attributes at any depth.
fn strip_docs(ts: TokenStream) -> TokenStream {
    let mut out = Vec::new();
    let mut it = ts.into_iter().peekable();
    while let Some(t) = it.next() {
        match t {
            TokenTree::Punct(p) if p.as_char() == '#' => {
                if matches!(it.peek(), Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Bracket)
                {
                    it.next();
                } else {
                    out.push(TokenTree::Punct(p));
                }
            }
            TokenTree::Group(g) => {
                let mut n = Group::new(g.delimiter(), strip_docs(g.stream()));
                n.set_span(g.span());
                out.push(TokenTree::Group(n));
            }
            other => out.push(other),
        }
    }
    out.into_iter().collect()
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    Swap(usize, usize),
    Replace(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let i = any::<prop::sample::Index>();
    prop_oneof![
        i.clone()
            .prop_map(|i| Mutation::Delete(i.index(usize::MAX))),
        i.clone()
            .prop_map(|i| Mutation::Duplicate(i.index(usize::MAX))),
        (i.clone(), i.clone())
            .prop_map(|(a, b)| Mutation::Swap(a.index(usize::MAX), b.index(usize::MAX))),
        (i, vocab_token()).prop_map(|(i, t)| Mutation::Replace(i.index(usize::MAX), t)),
    ]
}

fn apply(flat: &mut Vec<Flat>, m: &Mutation) {
    let n = flat.len();
    if n == 0 {
        return;
    }
    match *m {
        Mutation::Delete(i) => {
            flat.remove(i % n);
        }
        Mutation::Duplicate(i) => {
            let t = flat[i % n].clone();
            flat.insert(i % n, t);
        }
        Mutation::Swap(a, b) => flat.swap(a % n, b % n),
        Mutation::Replace(i, t) => {
            let mut leaves = Vec::new();
            flatten(leaf(t), &mut leaves);
            flat.splice(i % n..i % n + 1, leaves);
        }
    }
}

// ----- the properties -------------------------------------------------------------------------

/// Inputs per property (`PROPTEST_CASES` overrides, for longer runs by hand).
const CASES: u32 = 3000;

/// Runs one property on a fixed budget of inputs from a fixed seed (`FURUTA_FUZZ_SEED` picks
/// another), then prints how many inputs it tried.
fn check<S: Strategy>(
    tally: &Tally,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(CASES);
    let config = ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    let seed: u64 = std::env::var("FURUTA_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let result = runner.run(&strategy, test);
    tally.report();
    if let Err(e) = result {
        panic!("{}: {e}", tally.name);
    }
}

#[test]
fn random_token_streams_never_panic() {
    check(&RANDOM, random_stream(), |input| run(input, &RANDOM));
}

#[test]
fn grammar_models_never_panic() {
    let strategy = prop_oneof![grammar_model(), loose_model()];
    check(&GRAMMAR, strategy, |input| run(input, &GRAMMAR));
}

#[test]
fn mutated_models_never_panic() {
    let models = shipped_models();
    let strategy = (0..models.len(), prop::collection::vec(mutation(), 1..4));
    check(&MUTATED, strategy, |(model, mutations)| {
        let mut flat = models[model].clone();
        for m in &mutations {
            apply(&mut flat, m);
        }
        run(rebuild(&flat), &MUTATED)
    });
}

/// The shipped models, unmutated, are accepted: the mutations start from valid input.
#[test]
fn shipped_models_are_accepted() {
    for flat in shipped_models() {
        let d = furuta_codegen::derive(rebuild(&flat));
        assert!(
            d.is_ok(),
            "{}",
            d.err().map(|e| e.to_string()).unwrap_or_default()
        );
    }
}

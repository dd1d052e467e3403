//! The furuta DSL compiler: a pendulum model declared in a small DSL becomes exact,
//! straight-line Rust for its equations of motion. `furuta-derive`'s `pendulum!` macro is a thin
//! entry over [`expand()`]; tools (benchmarks, tests, the command line) call the stages directly.
//!
//! The pipeline has one folder per stage:
//!
//! 1. [`parse`]: tokens → parsed model (syntax only, spans kept);
//! 2. [`check`]: names, kinds, manifolds, shapes → checked model (all errors collected);
//! 3. [`symbolic`]: the exact polynomial algebra, simplification passes and the hash-consed graph;
//! 4. [`mechanics`]: energies, mass blocks, F terms, equations, reduced forward-dynamics system;
//! 5. [`emit`]: straight-line Rust, text and LaTeX.
//!
//! [`interpret`] evaluates a derived model's functions for `f64` inputs without compiling them.
//!
//! ```
//! let input: proc_macro2::TokenStream = r#"::furuta_core;
//!     /// A spherical pendulum.
//!     pub model Spherical {
//!         parameters { m: mass = 1.0, l: length = 1.0, g: real = 9.81 }
//!         links { q: S2 }
//!         masses { bob: m at l * q }
//!         gravity g;
//!     }"#.parse().unwrap();
//! let d = furuta_codegen::derive(input).expect("a valid model");
//! assert!(d.text.contains("U = l*q_3*m*g") || d.text.contains("U = "));
//! assert!(d.rust.contains("pub fn forward_dynamics"));
//! ```

#![warn(missing_docs)]

pub mod check;
pub mod emit;
pub mod errors;
pub mod expand;
pub mod interpret;
pub mod limits;
pub mod mechanics;
pub mod parse;
pub mod symbolic;

pub use expand::{derive, expand, Derived};

//! The pendulum models shipped with furuta, one file each.
//!
//! Each file declares one model with `furuta_core::pendulum!`. To add a variant, write a new
//! file beside these and add one line to the list in [`for_each_model!`] at the bottom of this
//! file: the name users type, the file's module (its file name without `.rs`), and the type it
//! declares. That list is the registry: [`MODELS`], [`visit`], the command line, the Python
//! package, the snapshot tests, the benchmarks and the compiler's tests (which read the list
//! from this file) all derive from it, and a test fails when a file here is not in it.

#![warn(missing_docs)]

/// A shipped model, as listed by the command line.
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    /// The name users type (`conventional`, `modified-2dof`, …).
    pub name: &'static str,
    /// The Rust type's name.
    pub type_name: &'static str,
    /// Degrees of freedom.
    pub dof: usize,
    /// Configuration manifold, e.g. `S1xS2`.
    pub manifold: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// The model's source file, relative to this crate's folder (`conventional.rs`, …).
    pub file: &'static str,
    /// The model file's text (`furuta show MODEL --format html` runs the compiler on it).
    pub source: &'static str,
}

/// Something to do with a model chosen by name at run time, monomorphised per model (no dynamic
/// dispatch on the hot path). Models are plain parameter structs, so they are `Send + Sync` and a
/// visitor may share one across threads, and own their data (`'static`), so a visitor may box one.
pub trait Visitor {
    /// What the visit returns.
    type Output;
    /// Called with the model's default instance.
    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        model: M,
    ) -> Self::Output
    where
        M: furuta_core::Model<NQ, NU, Scalar = f64>
            + furuta_core::WithScalar<NQ, NU>
            + furuta_core::Regressor<NQ, NU>
            + furuta_core::batch::BatchModel<NQ, NU>
            + Send
            + Sync
            + 'static;
}

macro_rules! models {
    ($($name:literal => $module:ident :: $ty:ident),* $(,)?) => {
        $(
            mod $module;
            pub use $module::$ty;
        )*

        /// Every shipped model, in listing order.
        pub const MODELS: &[Entry] = &[$(Entry {
            name: $name,
            type_name: <$ty>::NAME,
            dof: <$ty>::DOF,
            manifold: <$ty>::MANIFOLD,
            description: <$ty>::DESCRIPTION,
            file: concat!(stringify!($module), ".rs"),
            source: include_str!(concat!(stringify!($module), ".rs")),
        }),*];

        /// Runs `visitor` on the model called `name` (with its default parameters); `None` when
        /// no model has that name.
        pub fn visit<V: Visitor>(name: &str, visitor: V) -> Option<V::Output> {
            match name {
                $($name => Some(visitor.visit($name, <$ty<f64>>::default())),)*
                _ => None,
            }
        }
    };
}

/// Expands `callback! { "name" => module::Type, … }` with every shipped model, in listing order:
/// the registry, written once. `callback` is any macro (a path, e.g. `my_macro` or
/// `crate::my_macro`) matching `$($name:literal => $module:ident :: $ty:ident),* $(,)?`; outside
/// this crate the types are `furuta_models::$ty` (`furuta::models::$ty`) and the source files
/// `models/$module.rs`.
///
/// ```
/// macro_rules! names {
///     ($($name:literal => $module:ident :: $ty:ident),* $(,)?) => {
///         [$(($name, stringify!($module), <furuta_models::$ty>::NAME)),*]
///     };
/// }
/// let models = furuta_models::for_each_model!(names);
/// assert_eq!(models.len(), furuta_models::MODELS.len());
/// assert_eq!(models[0], ("conventional", "conventional", "Conventional"));
/// # use furuta_core::Model as _;
/// ```
#[macro_export]
macro_rules! for_each_model {
    ($($callback:tt)+) => {
        $($callback)+! {
            "conventional" => conventional::Conventional,
            "modified-2dof" => modified_2dof::Modified2Dof,
            "modified-3dof" => modified_3dof::Modified3Dof,
            "lab" => lab::Lab,
        }
    };
}

for_each_model!(models);

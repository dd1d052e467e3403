//! The arithmetic operation count of a generated function.
//!
//! One type for both sides of the proc macro: the compiler (`furuta-codegen`) counts into it
//! while it builds each expression, and the runtime (`furuta-core`, which re-exports it as
//! `furuta_core::OpCount`) publishes the counts as `Model::OPS`. It lives in its own crate
//! because neither side can depend on the other: the runtime depends on the macro, which
//! depends on the compiler, and the compiler must not pull the runtime's linear algebra into
//! every build of the macro. It has no dependencies and no `std`.
//!
//! ```
//! use furuta_opcount::OpCount;
//! let a = OpCount { add: 3, mul: 5, div: 1, sqrt: 0 };
//! let b = OpCount { mul: 2, ..OpCount::default() };
//! assert_eq!((a + b).total(), 11);
//! ```
#![no_std]

/// Arithmetic operations of one generated function, counted at expansion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct OpCount {
    /// Additions and subtractions.
    pub add: u32,
    /// Multiplications.
    pub mul: u32,
    /// Divisions.
    pub div: u32,
    /// Square roots.
    pub sqrt: u32,
}

impl OpCount {
    /// All operations.
    #[must_use]
    pub const fn total(&self) -> u32 {
        self.add + self.mul + self.div + self.sqrt
    }
}

impl core::ops::Add for OpCount {
    type Output = OpCount;

    fn add(self, o: OpCount) -> OpCount {
        OpCount {
            add: self.add + o.add,
            mul: self.mul + o.mul,
            div: self.div + o.div,
            sqrt: self.sqrt + o.sqrt,
        }
    }
}

impl core::ops::AddAssign for OpCount {
    fn add_assign(&mut self, o: OpCount) {
        *self = *self + o;
    }
}

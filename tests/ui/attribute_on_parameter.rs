// Only doc comments may be written on a model's items: another attribute on a parameter would be
// pasted onto its field (`#[cfg(any())]` removed the field the generated code reads).
furuta::pendulum! {
    pub model AttributeOnParameter {
        parameters {
            /// A documented mass: fine.
            m1: mass = 0.2,
            #[cfg(any())]
            L1: length = 0.3,
        }
        links { q1: S1 }
        masses { tip: m1 at L1 * C * q1 }
    }
}

fn main() {}

// A model with a DSL error still declares the generated type's methods, constants and `Model`
// implementation, so code calling them reports nothing more: the only errors are the models'
// own (no E0599 "no method named …", no E0277 "trait bound not satisfied").
use furuta::nalgebra::SVector;
use furuta::Model;

furuta::pendulum! {
    pub model Broken {
        parameters { m1: mass = 0.2, L1: length = 0.3 }
        links { q1: S1, q2: S2 }
        masses { tip: m1 at L1 * C * q1 + L1 * q9 }
        torques { u on q1 }
    }
}

furuta::pendulum! {
    pub model Unparsed {
        parameters { m1: mass = 0.2 }
        links { q1: S1 }
        masses { tip: m1 at C * }
    }
}

fn energy<M: Model<5, 1, Scalar = f64>>(m: &M, q: &SVector<f64, 5>) -> f64 {
    m.energy(q, q)
}

pub fn uses() -> f64 {
    let m = Broken::new();
    let q = SVector::<f64, 5>::zeros();
    let u = SVector::<f64, 1>::zeros();
    let qdd = m.forward_dynamics(&q, &q, &u);
    let j = m.forward_dynamics_jacobians(&q, &q, &u);
    let block: furuta::nalgebra::SMatrix<f64, 2, 3> = m.mass_block_1_2(&q);
    let tip = m.positions(&q)[0];
    let r = m.residual(&q, &q, &qdd, &u);
    let names = Broken::<f64>::PARAMETERS.len() + Broken::<f64>::NQ + Broken::<f64>::TORQUES.len();
    let p = Unparsed::new();
    let q2 = SVector::<f64, 2>::zeros();
    let u0 = SVector::<f64, 0>::zeros();
    let e = p.kinetic_energy(&q2, &q2) + p.forward_dynamics(&q2, &q2, &u0)[0];
    let simulated = <Unparsed as Model<2, 0>>::DOF;
    energy(&m, &q) + j.qdd[0] + block[0] + tip[0] + r[0] + e + (names + simulated) as f64 + m.m1
}

fn main() {}

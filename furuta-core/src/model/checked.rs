//! The checked entry points beside the unchecked [`Model`] methods: a model's parameters
//! against their kinds, a state's layout against the model's, and the forward dynamics with
//! every argument validated.

use nalgebra::SVector;

use super::Model;
use crate::state::{all_finite, State, StateError};

/// Checks every parameter of `model` against its declared kind
/// ([`ParameterKind::accepts`](crate::ParameterKind::accepts)).
///
/// # Errors
/// [`StateError::InvalidParameter`] for the first invalid one.
pub fn check_parameters<M, const NQ: usize, const NU: usize>(model: &M) -> Result<(), StateError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    for (i, info) in M::PARAMETERS.iter().enumerate() {
        let value = model.parameter(i).unwrap_or(f64::NAN);
        if !info.kind.accepts(value) {
            return Err(StateError::InvalidParameter {
                name: info.name,
                kind: info.kind,
                value,
            });
        }
    }
    Ok(())
}

/// Checks that `state` has the layout of `M`.
///
/// # Errors
/// [`StateError::Manifolds`].
pub fn check_layout_of<M, const NQ: usize, const NU: usize>(
    state: &State<NQ>,
) -> Result<(), StateError>
where
    M: Model<NQ, NU>,
{
    if state.manifolds() != M::MANIFOLDS {
        return Err(StateError::Manifolds { model: M::NAME });
    }
    Ok(())
}

/// Forward dynamics with every argument validated: the state's layout is the model's, the
/// parameters are valid for their kinds, the inputs are finite, and so is the result.
///
/// The [`Model`] methods themselves are the unchecked, zero-cost fast path (what the integrators
/// call in their inner loops); this is the entry point for values that come from outside.
///
/// ```
/// use furuta_core::state::{checked_forward_dynamics, State, StateError};
/// use furuta_core::nalgebra::{SVector, Vector3};
/// furuta_core::pendulum! {
///     /// A spherical pendulum with a torque on nothing.
///     pub model Spherical {
///         parameters { m: mass = 2.0, l: length = 1.5, g: real = 9.81 }
///         links { q: S2 }
///         masses { bob: m at l * q }
///         gravity g;
///     }
/// }
/// let mut p = Spherical::default();
/// let s = State::for_model(&p, Vector3::new(1.0, 0.0, 0.0), Vector3::zeros()).unwrap();
/// let qdd = checked_forward_dynamics(&p, &s, &SVector::<f64, 0>::zeros()).unwrap();
/// assert!((qdd - Vector3::new(0.0, 0.0, -9.81 / 1.5)).norm() < 1e-12);
/// p.m = -1.0;
/// let err = checked_forward_dynamics(&p, &s, &SVector::<f64, 0>::zeros()).unwrap_err();
/// assert!(matches!(err, StateError::InvalidParameter { name: "m", .. }));
/// ```
///
/// # Errors
/// [`StateError::Manifolds`], [`StateError::InvalidParameter`], [`StateError::NonFiniteInput`]
/// or [`StateError::NonFiniteResult`].
pub fn checked_forward_dynamics<M, const NQ: usize, const NU: usize>(
    model: &M,
    state: &State<NQ>,
    input: &SVector<f64, NU>,
) -> Result<SVector<f64, NQ>, StateError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    check_layout_of::<M, NQ, NU>(state)?;
    check_parameters(model)?;
    if let Some(index) = input.iter().position(|x| !x.is_finite()) {
        return Err(StateError::NonFiniteInput { index });
    }
    let qdd = model.forward_dynamics(state.q(), state.qd(), input);
    if !all_finite(&qdd) {
        return Err(StateError::NonFiniteResult);
    }
    Ok(qdd)
}

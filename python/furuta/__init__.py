"""furuta: exact, angle-free equations of motion of Furuta pendulums, on numpy arrays.

The models are the ones the Rust crate ships (``furuta.models()``), generated at compile time
in the global formulation of Lee, Leok and McClamroch: each link is a unit vector (2 ambient
coordinates for an S¹ link, 3 for an S² link), and ``q``, ``qdot`` stack them link by link.

>>> import furuta, numpy as np
>>> m = furuta.Model("conventional", m1=0.3)
>>> qdd = m.forward_dynamics([1, 0, 0, -1], [0, 1, 0, 0], u=[0.0])
>>> qdd.shape
(4,)

A 2-D argument is a batch (one state a row), evaluated in Rust without the GIL and on all cores
when it is large. Bad input raises ``ValueError`` with the command line's messages.
"""

from ._furuta import Estimator, IntegrationError, Lqr, Model, SwingUp, filtered_difference, models

__all__ = ["Estimator", "IntegrationError", "Lqr", "Model", "SwingUp", "filtered_difference", "models"]


def _restore(name, params):
    """Rebuilds a pickled :class:`Model` from its name and parameters."""
    return Model(name, **params)


def _restore_lqr(name, params, Q, R, at):
    """Designs a pickled :class:`Lqr` again from its model, weights and equilibrium."""
    return Model(name, **params).lqr(Q=Q, R=R, at=at)

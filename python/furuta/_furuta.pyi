"""Type stubs of the extension module `furuta._furuta` (re-exported by `furuta`)."""

from typing import Any, Callable, Dict, List, Optional, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]

class ParameterDict(TypedDict):
    name: str
    kind: str
    default: float
    doc: str

class ModelDict(TypedDict):
    name: str
    dof: int
    manifold: str
    description: str
    nq: int
    nu: int
    torques: List[str]
    parameters: List[ParameterDict]

class IntegrationError(RuntimeError):
    """A simulation stopped before its end (Newton failure, blow-up, too many steps)."""

def models() -> List[ModelDict]:
    """The shipped models with their layout and parameters."""

class Lqr:
    """An LQR design at a rest equilibrium: `u = u* − K x`, `x = (ξ, ξ̇)` in the chart there."""

    @property
    def K(self) -> FloatArray: ...
    @property
    def S(self) -> FloatArray: ...
    @property
    def Q(self) -> FloatArray: ...
    @property
    def R(self) -> FloatArray: ...
    @property
    def eigenvalues(self) -> npt.NDArray[np.complex128]: ...
    @property
    def coords(self) -> List[str]: ...
    @property
    def q(self) -> FloatArray: ...
    @property
    def model(self) -> str: ...
    def __call__(self, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
        """`u` for one state (`(nu,)`) or a batch (`(rows, nu)`)."""

class SwingUp:
    """furuta's digital swing-up controller (`Model.swing_up`): one call per sample."""

    @property
    def catch_level(self) -> float: ...
    @property
    def unsaturated_level(self) -> float: ...
    @property
    def feasible(self) -> bool: ...
    @property
    def energy_shortfall(self) -> float: ...
    @property
    def rate(self) -> float: ...
    @property
    def u_max(self) -> float: ...
    @property
    def mode(self) -> str: ...
    @property
    def switches(self) -> int: ...
    def reset(self) -> None: ...
    def __call__(self, q: ArrayLike, qdot: Optional[ArrayLike] = None) -> FloatArray:
        """The input to hold until the next sample."""

Controller = Union[Lqr, SwingUp, Callable[[float, FloatArray, FloatArray], ArrayLike]]

class Model:
    """A shipped model with its parameter values; pickles by name and parameters."""

    def __init__(self, name: str, **params: float) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def dof(self) -> int: ...
    @property
    def manifold(self) -> str: ...
    @property
    def links(self) -> List[str]: ...
    @property
    def torques(self) -> List[str]: ...
    @property
    def description(self) -> str: ...
    @property
    def params(self) -> Dict[str, float]: ...
    @property
    def parameters(self) -> List[ParameterDict]: ...
    def forward_dynamics(self, q: ArrayLike, qdot: ArrayLike, u: Optional[ArrayLike] = None) -> FloatArray:
        """`q̈` of one state (`(nq,)`) or a batch (`(rows, nq)`)."""
    def energy(self, q: ArrayLike, qdot: ArrayLike) -> Union[float, FloatArray]:
        """`T + U`: a float for one state, `(rows,)` for a batch."""
    def jacobian(self, q: ArrayLike, qdot: ArrayLike, u: Optional[ArrayLike] = None) -> Dict[str, FloatArray]:
        """`qddot`, `q` (∂q̈/∂q), `qdot` (∂q̈/∂q̇), `u` (∂q̈/∂u)."""
    def linearize(
        self,
        at: Union[str, ArrayLike, None] = None,
        qdot: Optional[ArrayLike] = None,
        u: Optional[ArrayLike] = None,
    ) -> Dict[str, Any]:
        """`A`, `B`, `M`, `K`, `q`, `coords`, `eigenvalues`, `controllable`, `drift`."""
    def lqr(
        self,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        at: Union[str, ArrayLike, None] = None,
    ) -> Lqr: ...
    def swing_up(
        self,
        u_max: float,
        rate: float,
        delay: bool = False,
        encoder_counts: Optional[int] = None,
        observer: str = "kalman",
        q_noise: Optional[float] = None,
    ) -> SwingUp: ...
    def simulate(
        self,
        q0: ArrayLike,
        qdot0: ArrayLike,
        dt: float,
        steps: Optional[int] = None,
        t_end: Optional[float] = None,
        integrator: str = "lgvi",
        u: Optional[ArrayLike] = None,
        controller: Optional[Controller] = None,
        every: int = 1,
        tol: float = 1e-10,
    ) -> Dict[str, Any]:
        """`t`, `q`, `qdot`, `energy`, `diagnostics`, `notes`."""
    def estimator(
        self,
        rate: float,
        encoder_counts: int,
        q_noise: Optional[ArrayLike] = None,
        direction_noise: float = 0.01,
        initial_rate_std: float = 1.0,
        substeps: int = 1,
    ) -> "Estimator":
        """An extended Kalman filter on the manifold: an encoder on every S¹ link, a direction on every S² link."""
    def __reduce__(self) -> Tuple[Callable[..., "Model"], Tuple[str, Dict[str, float]]]: ...

class Estimator:
    """An extended Kalman filter on the manifold for a model's rig (see `Model.estimator`)."""

    def update(self, measurement: ArrayLike, u: Optional[ArrayLike] = None) -> Tuple[FloatArray, FloatArray]:
        """One sample: `u` the input applied since the previous sample; returns `(q, qdot)`."""
    def filter(self, measurements: ArrayLike, inputs: ArrayLike) -> Dict[str, FloatArray]:
        """A whole recording with a fresh filter: `q`, `qdot`, `std`, `nis`."""
    def reset(self) -> None: ...
    @property
    def std(self) -> Optional[FloatArray]: ...
    @property
    def measured(self) -> int: ...

def filtered_difference(angles: ArrayLike, rate: float, cutoff: float) -> FloatArray:
    """The first-order filtered difference of each column of `angles`."""

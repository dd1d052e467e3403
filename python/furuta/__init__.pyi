from typing import Dict

import numpy.typing as npt

from ._furuta import IntegrationError as IntegrationError
from ._furuta import Lqr as Lqr
from ._furuta import SwingUp as SwingUp
from ._furuta import Model as Model
from ._furuta import models as models

__all__ = ["IntegrationError", "Lqr", "Model", "SwingUp", "models"]

def _restore(name: str, params: Dict[str, float]) -> Model: ...
def _restore_lqr(name: str, params: Dict[str, float], Q: npt.ArrayLike, R: npt.ArrayLike, at: npt.ArrayLike) -> Lqr: ...

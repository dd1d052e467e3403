from typing import Dict

import numpy.typing as npt

from ._furuta import Estimator as Estimator
from ._furuta import IntegrationError as IntegrationError
from ._furuta import Lqr as Lqr
from ._furuta import SwingUp as SwingUp
from ._furuta import Model as Model
from ._furuta import filtered_difference as filtered_difference
from ._furuta import models as models

__all__ = ["Estimator", "IntegrationError", "Lqr", "Model", "SwingUp", "filtered_difference", "models"]

def _restore(name: str, params: Dict[str, float]) -> Model: ...
def _restore_lqr(name: str, params: Dict[str, float], Q: npt.ArrayLike, R: npt.ArrayLike, at: npt.ArrayLike) -> Lqr: ...

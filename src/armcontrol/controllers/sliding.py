"""What the sliding-mode family shares besides its compiled laws: the sampled-loop check.

The sliding variables S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė (eq 18, 51) are computed
inside the compiled laws (:mod:`armcontrol.controllers.laws`).
"""

from __future__ import annotations

import numpy as np

from .._types import Array
from ..errors import InvalidParameterError
from ..models import Manipulator


def check_sampled_stability(model: Manipulator, gain: Array, sample_time: float, what: str) -> None:
    """Reject a torque-level feedback gain that the sampled loop cannot sustain.

    A feedback τ = g·S on a joint of inertia M makes, sampled every T_s with zero-order hold,
    S_{k+1} ≈ (I − T_s M⁻¹ G) S_k, which diverges once T_s λ_max(M⁻¹ G) ≥ 2. The check uses
    M̂ at q = 0 (a necessary condition there, not a proof of stability elsewhere).
    """
    M = model.mass_matrix(np.zeros(model.n_joints))
    lam_max = float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(M, np.diag(gain))))))
    if sample_time * lam_max >= 2.0:
        raise InvalidParameterError(
            f"{what} is too large for sample_time = {sample_time:g} s on {model.name}: "
            f"T_s·λ_max(M̂⁻¹·gain) = {sample_time * lam_max:.3g} >= 2 makes the sampled loop "
            f"diverge; lower it (per joint, in proportion to the joint inertia) or the sample time"
        )

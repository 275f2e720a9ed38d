"""Shape checks of armcontrol.fuzzy that close gaps found by mutation testing
(docs/testing.md): each parameter of a fuzzy set takes part in the broadcast that ``x`` must
join, whichever of them carries the shape."""

from __future__ import annotations

import numpy as np
import pytest

from armcontrol.errors import InvalidParameterError
from armcontrol.fuzzy import triangular

_SHAPED = np.array([0.0, 0.25])


@pytest.mark.parametrize(
    ("params", "want"),
    [
        # (x - a) / (b - a) left of the peak, (c - x) / (c - b) right of it
        ((_SHAPED, 0.5, 1.0), [[1.0, 1.0], [0.5, 0.5]]),
        ((0.0, _SHAPED + 0.5, 1.0), [[1.0, 2 / 3], [0.5, 1.0]]),
        ((0.0, 0.5, _SHAPED + 1.0), [[1.0, 1.0], [0.5, 2 / 3]]),
    ],
    ids=["a", "b", "c"],
)
def test_x_must_broadcast_against_the_one_shaped_triangle_parameter(
    params: tuple, want: list
) -> None:
    with pytest.raises(InvalidParameterError) as info:
        triangular(np.zeros(3), *params)
    assert str(info.value) == (
        "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)"
    )
    # a broadcastable x: one row per point (0.5, 0.75), one column per set
    np.testing.assert_allclose(triangular(np.array([[0.5], [0.75]]), *params), want, rtol=1e-15)

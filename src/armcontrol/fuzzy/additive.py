"""Additive fuzzy systems: a sum of small grid rule bases over subsets of the inputs.

``f(x) = sum_t g_t(x_{S_t})``

where each term ``g_t`` is a :class:`~armcontrol.fuzzy.rulebase.GridRuleBase` over a few of
the ``p`` inputs (the index tuple ``S_t``).  The rule count is the sum of the terms' grids,
``sum_t prod_{i in S_t} m_i``, instead of the ``prod_i m_i`` of one grid over all inputs.

With triangular partitions (:class:`GridRuleBase` with ``membership="triangular"``) the sum is
itself one zero-order TSK system with product inference and weighted-average defuzzification:
each term's firing strengths sum to 1, so the rules of all ``T`` terms together, with "don't
care" on the inputs a term does not read and consequents ``T * theta``, give exactly ``f``
(:meth:`AdditiveRuleBase.to_rule_base` builds that rule base).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_int
from ..errors import InvalidParameterError, InvalidTypeError
from .membership import MembershipFunction
from .rulebase import GridRuleBase, RuleBase, _as_points, _finish, _triangular_partition

__all__ = ["AdditiveRuleBase"]


class AdditiveRuleBase:
    """Sum of grid rule bases over subsets of the inputs, ``f(x) = sum_t g_t(x_{S_t})``.

    Parameters
    ----------
    n_inputs : int, >= 1
        Number of inputs ``p`` of ``f``.
    terms : sequence of (inputs, GridRuleBase)
        At least one term; ``inputs`` are distinct indices in ``[0, p)``, one per input of the
        term's rule base, in the order of its inputs.  All terms have the same output shape.

    Raises
    ------
    InvalidTypeError
        If ``terms`` is not a sequence of pairs, a term's rule base is not a
        :class:`GridRuleBase` or an index is not an integer.
    InvalidParameterError
        On no terms, an item that is not a pair, an index out of range or repeated, a term
        whose rule base has another number of inputs than its index tuple, or terms with
        different output shapes.
    """

    def __init__(self, n_inputs: int, terms: Sequence[tuple[Sequence[int], GridRuleBase]]) -> None:
        p = as_int("n_inputs", n_inputs)
        try:
            items = [(tuple(inputs), grid) for inputs, grid in terms]
        except TypeError as exc:  # not a sequence, or an item or its inputs not one
            raise InvalidTypeError(
                f"terms must be a sequence of (inputs, GridRuleBase) pairs, got {terms!r}"
            ) from exc
        except ValueError as exc:  # an item that is not a pair
            raise InvalidParameterError(
                f"terms must be a sequence of (inputs, GridRuleBase) pairs, got {terms!r}"
            ) from exc
        if not items:
            raise InvalidParameterError("terms must contain at least one term, got 0")
        checked: list[tuple[tuple[int, ...], GridRuleBase]] = []
        for t, (inputs, grid) in enumerate(items):
            if not isinstance(grid, GridRuleBase):
                raise InvalidTypeError(
                    f"terms[{t}] must pair an index tuple with a GridRuleBase, got "
                    f"{type(grid).__name__}"
                )
            whole = all(
                isinstance(i, (int, np.integer)) and not isinstance(i, (bool, np.bool_))
                for i in inputs
            )
            idx = tuple(int(i) for i in inputs) if whole else ()
            if (
                not whole
                or len(idx) != grid.n_inputs
                or len(set(idx)) != len(idx)
                or any(not 0 <= i < p for i in idx)
            ):
                # a non-integer index is a wrong type, a bad integer a wrong value
                error = InvalidParameterError if whole else InvalidTypeError
                raise error(
                    f"terms[{t}] inputs must be {grid.n_inputs} distinct indices in [0, {p}) "
                    f"(one per input of its rule base), got {inputs!r}"
                )
            if grid.output_shape != items[0][1].output_shape:
                raise InvalidParameterError(
                    f"terms[{t}] must have output shape {items[0][1].output_shape} like "
                    f"terms[0], got {grid.output_shape}"
                )
            checked.append((idx, grid))
        self._n_inputs = p
        self._terms = tuple(checked)

    # ---- properties -----------------------------------------------------------------------

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``p``."""
        return self._n_inputs

    @property
    def terms(self) -> tuple[tuple[tuple[int, ...], GridRuleBase], ...]:
        """The terms, each ``(inputs, rule base)``."""
        return self._terms

    @property
    def n_rules(self) -> int:
        """Number of rules, the sum over the terms."""
        return sum(grid.n_rules for _, grid in self._terms)

    @property
    def output_shape(self) -> tuple[int, ...]:
        """``()`` for a scalar system, ``(n_out,)`` otherwise."""
        return self._terms[0][1].output_shape

    # ---- evaluation -----------------------------------------------------------------------

    def __call__(self, x: ArrayLike) -> Any:
        """Evaluate ``f(x)``, the sum of the terms in their order.

        Parameters
        ----------
        x : array_like, shape (p,) or (B, p)
            One point or a batch (any leading shape).

        Returns
        -------
        ndarray or numpy.float64
            Shape ``output_shape`` for one point (a NumPy scalar if the system is scalar),
            ``(B,) + output_shape`` for a batch.
        """
        x2, lead = _as_points(x, self._n_inputs)
        total = np.zeros((x2.shape[0], *self.output_shape))
        for inputs, grid in self._terms:
            total += np.asarray(grid(x2[:, list(inputs)])).reshape(total.shape)
        return _finish(total, lead, self.output_shape)

    def to_rule_base(self) -> RuleBase:
        """The same system as one :class:`RuleBase` (triangular terms only).

        Rule ``l`` of term ``t`` names the term's inputs (``None``, don't care, elsewhere) and
        has the consequent ``T * theta_tl``: each term's firing strengths sum to 1, so the
        weighted average over all ``T`` terms' rules is the sum of the terms.

        Raises
        ------
        InvalidParameterError
            If a term has Gaussian sets (its firing strengths are normalised per term, so the
            sum is not one rule base's weighted average).
        """
        n_terms = len(self._terms)
        antecedents: list[list[MembershipFunction | None]] = []
        consequents: list[Any] = []
        for t, (inputs, grid) in enumerate(self._terms):
            if grid.membership != "triangular":
                raise InvalidParameterError(
                    f"to_rule_base needs triangular terms, got {grid.membership!r} sets in "
                    f"terms[{t}]"
                )
            sets = [_triangular_partition(c) for c in grid.centers]
            for rule in np.ndindex(*grid.grid_shape):
                row: list[MembershipFunction | None] = [None] * self._n_inputs
                for i, j in zip(inputs, rule, strict=True):
                    row[i] = sets[inputs.index(i)][j]
                antecedents.append(row)
            consequents.extend(n_terms * grid.theta)
        return RuleBase(antecedents, np.asarray(consequents))

    def __repr__(self) -> str:
        return (
            f"AdditiveRuleBase(n_inputs={self._n_inputs}, n_terms={len(self._terms)}, "
            f"n_rules={self.n_rules}, output_shape={self.output_shape})"
        )

"""Uncertain plants drawn from stated distributions (the Monte Carlo study's population).

Each uncertain quantity has its own random stream, spawned in a fixed order from the study's
seed (:data:`QUANTITIES`), so adding or changing one distribution never changes the draws of
another, and plant i is the same plant for every controller (a paired comparison). Draws are
independent (plain Monte Carlo, not a space-filling design): the bootstrap intervals of the
report assume independent plants.

A draw outside a quantity's physical range (a scale ≤ 0, a negative mass) is refused with the
quantity named — never clipped; a normal distribution for a positive quantity must keep five
standard deviations above zero when it is defined (use a log-normal otherwise).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._types import Array
from ...errors import InvalidParameterError

__all__ = [
    "CHANGE_QUANTITIES",
    "DISTRIBUTIONS",
    "QUANTITIES",
    "Distribution",
    "PlantSamples",
    "draw_plants",
]

#: Distribution kinds and their parameters.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "constant": ("value",),
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("median", "sigma"),
}

#: Uncertain quantities, in the order their streams are spawned: name -> (unit, shape kind,
#: lower bound, whether the bound is excluded). Shape kind: "link" (one value per link, or one
#: shared by all links), "axis" (3 values, x y z), "scalar".
QUANTITIES: dict[str, tuple[str, str, float, bool]] = {
    "mass_scale": ("", "link", 0.0, True),
    "inertia_scale": ("", "link", 0.0, True),
    "payload_mass": ("kg", "scalar", 0.0, False),
    "payload_offset": ("m", "axis", -np.inf, False),
    "friction_scale": ("", "scalar", 0.0, False),
}

#: What a change during the run ([change], :class:`armcontrol.simulation.PlantChange`) may
#: draw, in the order of their streams (spawned after the noise seeds' stream): when it
#: begins and how long it takes (s), and the plant's numbers after it. Drawn values are named
#: ``change_<name>`` in :class:`PlantSamples`.
CHANGE_QUANTITIES: dict[str, tuple[str, str, float, bool]] = {
    "start": ("s", "scalar", 0.0, False),
    "ramp": ("s", "scalar", 0.0, False),
    "mass_scale": QUANTITIES["mass_scale"],
    "inertia_scale": QUANTITIES["inertia_scale"],
    "payload_mass": QUANTITIES["payload_mass"],
    "friction_scale": QUANTITIES["friction_scale"],
}

#: Prefix of the drawn values of a change in :attr:`PlantSamples.values`.
CHANGE_PREFIX = "change_"


def quantity(name: str) -> tuple[str, str, float, bool]:
    """(unit, shape kind, lower bound, bound excluded) of a drawn value: a quantity of
    :data:`QUANTITIES`, or ``change_<name>`` of :data:`CHANGE_QUANTITIES`."""
    if name.startswith(CHANGE_PREFIX):
        return CHANGE_QUANTITIES[name.removeprefix(CHANGE_PREFIX)]
    return QUANTITIES[name]


#: Default value of a quantity with no distribution in the file.
DEFAULTS = {
    "mass_scale": 1.0,
    "inertia_scale": 1.0,
    "payload_mass": 0.0,
    "payload_offset": 0.0,
    "friction_scale": 0.0,
}


@dataclass(frozen=True)
class Distribution:
    """One quantity's distribution: ``kind`` with its ``parameters`` (see
    :data:`DISTRIBUTIONS`); ``independent`` draws each link's (or axis') value separately, else
    one value is shared by all links (axes)."""

    kind: str
    parameters: Mapping[str, float]
    independent: bool = False

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise InvalidParameterError(
                f"distribution must be one of {sorted(DISTRIBUTIONS)}, got {self.kind!r}"
            )
        want = set(DISTRIBUTIONS[self.kind])
        if set(self.parameters) != want:
            raise InvalidParameterError(
                f"a {self.kind} distribution takes {sorted(want)}, got {sorted(self.parameters)}"
            )
        p = self.parameters
        if self.kind == "uniform" and not p["low"] <= p["high"]:
            raise InvalidParameterError(f"uniform: low must be <= high, got {dict(p)}")
        if self.kind == "normal" and not p["std"] >= 0:
            raise InvalidParameterError(f"normal: std must be >= 0, got {p['std']}")
        if self.kind == "lognormal" and not (p["median"] > 0 and p["sigma"] >= 0):
            raise InvalidParameterError(
                f"lognormal: median must be > 0 and sigma >= 0, got {dict(p)}"
            )

    def support_low(self) -> float:
        """The smallest value the distribution can give (−inf for a normal)."""
        p = self.parameters
        return {
            "constant": lambda: p["value"],
            "uniform": lambda: p["low"],
            "normal": lambda: p["mean"] - 5.0 * p["std"] if p["std"] > 0 else p["mean"],
            "lognormal": lambda: 0.0 if p["sigma"] > 0 else p["median"],
        }[self.kind]()

    def support_high(self) -> float:
        """The largest value the distribution can give (inf for a log-normal; a normal's
        mean + 5 std, as :meth:`support_low` takes mean − 5 std)."""
        p = self.parameters
        return {
            "constant": lambda: p["value"],
            "uniform": lambda: p["high"],
            "normal": lambda: p["mean"] + 5.0 * p["std"],
            "lognormal": lambda: np.inf if p["sigma"] > 0 else p["median"],
        }[self.kind]()

    def sample(self, rng: np.random.Generator, size: tuple[int, ...]) -> Array:
        """``size`` independent draws.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random stream to draw from.
        size : tuple of int
            Shape of the returned array.
        """
        p = self.parameters
        if self.kind == "constant":
            return np.full(size, p["value"])
        if self.kind == "uniform":
            return rng.uniform(p["low"], p["high"], size)
        if self.kind == "normal":
            return rng.normal(p["mean"], p["std"], size)
        return p["median"] * np.exp(p["sigma"] * rng.standard_normal(size))


def check_support(name: str, dist: Distribution) -> None:
    """Refuse a distribution that can leave the quantity's physical range (see module doc);
    ``name`` is a quantity of :data:`QUANTITIES` or ``change_<name>``."""
    _, _, bound, strict = quantity(name)
    low = dist.support_low()
    bad = low <= bound if strict else low < bound
    if dist.kind == "lognormal":
        bad = bad and bound > 0
    if bad:
        rel = ">" if strict else ">="
        raise InvalidParameterError(
            f"{name}: the {dist.kind} distribution {dict(dist.parameters)} reaches {low:g}, and "
            f"{name} must be {rel} {bound:g}"
            + (
                " (a normal must keep 5 std above it: use a lognormal)"
                if dist.kind == "normal"
                else ""
            )
        )


@dataclass(frozen=True)
class PlantSamples:
    """N plants' uncertain parameters: ``values`` name -> (N, k) array (k = links, 3 axes or 1)
    and ``seeds`` (N,) the noise seed of each plant."""

    values: dict[str, Array]
    seeds: NDArray[np.int64]

    @property
    def count(self) -> int:
        """N."""
        return int(self.seeds.shape[0])

    def columns(self) -> dict[str, Array]:
        """Flat named columns (e.g. ``mass_scale_1``, ``payload_offset_x``) for tables."""
        out: dict[str, Array] = {}
        for name, v in self.values.items():
            kind = quantity(name)[1]
            if kind == "scalar":
                out[name] = v[:, 0]
            else:
                labels = "xyz" if kind == "axis" else [str(i + 1) for i in range(v.shape[1])]
                for j, lab in enumerate(labels):
                    out[f"{name}_{lab}"] = v[:, j]
        return out

    def rows(self, start: int, stop: int) -> PlantSamples:
        """Plants ``start`` .. ``stop - 1``."""
        return PlantSamples(
            {k: v[start:stop] for k, v in self.values.items()}, self.seeds[start:stop]
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain lists (picklable and JSON-friendly)."""
        return {
            "values": {k: v.tolist() for k, v in self.values.items()},
            "seeds": self.seeds.tolist(),
        }


def _draw(
    name: str, dist: Distribution, count: int, n_links: int, ss: np.random.SeedSequence
) -> Array:
    """``count`` draws of quantity ``name`` (see :func:`quantity`) from stream ``ss``, plant
    after plant: (count, width)."""
    _, kind, bound, strict = quantity(name)
    width = {"link": n_links, "axis": 3, "scalar": 1}[kind]
    check_support(name, dist)
    rng = np.random.default_rng(ss)
    if dist.independent or width == 1:
        v = dist.sample(rng, (count, width))
    else:
        v = np.repeat(dist.sample(rng, (count, 1)), width, axis=1)
    if np.any(v <= bound if strict else v < bound):
        raise InvalidParameterError(f"{name}: a draw left the range ({bound:g}, ...)")
    return v


def draw_plants(
    count: int,
    n_links: int,
    distributions: Mapping[str, Distribution],
    seed: int,
    change: Mapping[str, Distribution] | None = None,
) -> PlantSamples:
    """Draw ``count`` plants.

    Parameters
    ----------
    count : int
        Number of plants N.
    n_links : int
        Links (joints) of the robot.
    distributions : mapping of quantity name to Distribution
        Quantities of :data:`QUANTITIES`; the others keep :data:`DEFAULTS`.
    seed : int
        The study's seed: stream i of ``SeedSequence(seed)`` draws quantity i of
        :data:`QUANTITIES`, the next stream the noise seeds, the streams after it the
        quantities of a change (:data:`CHANGE_QUANTITIES`, in their order). Each stream draws
        plant after plant, so plant i does not depend on ``count``, and a spawned stream does
        not depend on how many are spawned, so adding a change leaves every other draw as it
        was.
    change : mapping of name to Distribution, optional
        A change during the run: quantities of :data:`CHANGE_QUANTITIES` (``start`` is
        required), drawn as ``change_<name>``.

    Returns
    -------
    PlantSamples
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidParameterError(f"count must be an integer >= 1, got {count!r}")
    unknown = sorted(set(distributions) - set(QUANTITIES))
    if unknown:
        raise InvalidParameterError(
            f"unknown uncertain quantity {unknown[0]!r}; known: {', '.join(QUANTITIES)}"
        )
    change = {} if change is None else change
    bad = sorted(set(change) - set(CHANGE_QUANTITIES))
    if bad:
        raise InvalidParameterError(
            f"a change cannot draw {bad[0]!r}; it draws {', '.join(CHANGE_QUANTITIES)}"
        )
    if change and "start" not in change:
        raise InvalidParameterError("a change needs a start (a time or its distribution)")
    streams = np.random.SeedSequence(seed).spawn(len(QUANTITIES) + 1 + len(CHANGE_QUANTITIES))
    values: dict[str, Array] = {}
    for (name, (_, kind, _, _)), ss in zip(QUANTITIES.items(), streams, strict=False):
        dist = distributions.get(name)
        if dist is None:
            width = {"link": n_links, "axis": 3, "scalar": 1}[kind]
            values[name] = np.full((count, width), DEFAULTS[name])
        else:
            values[name] = _draw(name, dist, count, n_links, ss)
    noise = np.random.default_rng(streams[len(QUANTITIES)])
    seeds = noise.integers(0, 2**31 - 1, size=count, dtype=np.int64)
    for name, ss in zip(CHANGE_QUANTITIES, streams[len(QUANTITIES) + 1 :], strict=True):
        if name in change:
            key = CHANGE_PREFIX + name
            values[key] = _draw(key, change[name], count, n_links, ss)
    return PlantSamples(values, seeds)

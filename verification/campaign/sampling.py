r"""Sampling of a campaign: the values of sample ``i``, a pure function of ``(spec, i)``.

Samples are numbered ``0 .. N-1`` with :math:`N = n_{samples} \cdot n_{grid}`; sample
:math:`i` lies on grid point :math:`g = \lfloor i / n_{samples} \rfloor` of the full-factorial
product of the ``grid`` axes (spec order, the last axis fastest) and draws its random
quantities, in spec order, from ``numpy.random.default_rng((seed, i))``; a noise seed, if the
sample draws one, comes last from the same generator. Nothing depends on which worker runs the
sample or when, so the table is the same for any number of workers.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from verification.campaign.spec import CampaignSpec, Distribution

__all__ = ["draw", "grid_point", "sample_values"]

#: Upper bound of a drawn noise seed (the table's range of ``noise_seed``).
_SEED_HIGH = 2**31 - 1


def grid_point(spec: CampaignSpec, g: int) -> dict[str, Any]:
    """Values of grid point ``g`` (empty without grid axes)."""
    axes = spec.grid_axes
    if not axes:
        return {}
    point = next(itertools.islice(itertools.product(*(v for _, v in axes)), g, None))
    return {name: v for (name, _), v in zip(axes, point, strict=True)}


def draw(dist: Distribution, rng: np.random.Generator) -> Any:
    """One value of a ``uniform``/``normal``/``choice`` distribution."""
    if dist.kind == "uniform":
        return float(rng.uniform(dist.args[0], dist.args[1]))
    if dist.kind == "normal":
        return float(rng.normal(dist.args[0], dist.args[1]))
    return dist.args[int(rng.integers(len(dist.args)))]


def sample_values(spec: CampaignSpec, i: int) -> dict[str, Any]:
    """Every set value of sample ``i``: ``[fixed]``, the grid point, the draws (module doc)."""
    rng = np.random.default_rng((spec.seed, i))
    values: dict[str, Any] = dict(spec.fixed)
    values.update(grid_point(spec, i // spec.samples))
    for name, dist in spec.random:
        values[name] = draw(dist, rng)
    if spec.draws_noise_seed:
        values["noise_seed"] = int(rng.integers(0, _SEED_HIGH + 1))
    return values

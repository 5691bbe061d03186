"""The benchmark scenarios of Sec. V-A on the LIP (names used by ``cpwalk bench --scenario``).

=================  ==========================================================================
name               plant
=================  ==========================================================================
``nominal``        ideal LIP (no lag, no bias, no push)
``lag``            first-order ZMP lag T = 0.05 s (eq. 24)
``bias_pos``       COM measurement error Δx_c = (+0.01, +0.01) m (eq. 16)
``bias_neg``       COM measurement error Δx_c = (-0.01, -0.01) m
``push_forward``   60 N forward on the COM for 0.1 s (6 N s) from t = 2.0 s, mid single
                   support of step 2 (1.6-2.4 s)
``push_lateral``   40 N to the right for 0.1 s (4 N s) from t = 2.0 s: outwards over the
                   edge of the right stance foot of step 2
=================  ==========================================================================

The plant mass is 50 kg, so the forward push changes the COM velocity by 0.12 m/s and the CP
by 0.12 / ω ≈ 0.034 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cpmodel.errors import InvalidParameterError
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import PushProfile

__all__ = ["CONTROLLERS", "SCENARIOS", "Scenario", "get_scenario"]

#: Controller names of the benchmark.
CONTROLLERS: tuple[str, ...] = ("cpt", "cps", "preview")


@dataclass(frozen=True)
class Scenario:
    """A plant configuration of the benchmark."""

    name: str
    description: str
    zmp_lag: float = 0.0
    com_bias: tuple[float, float] = (0.0, 0.0)
    push: PushProfile | None = field(default=None)
    mass: float = 50.0

    def plant(self, com_height: float = 0.8, gravity: float = 9.81) -> LipPlantParameters:
        """The plant parameters of this scenario."""
        return LipPlantParameters(
            com_height=com_height,
            gravity=gravity,
            zmp_lag=self.zmp_lag,
            com_bias=self.com_bias,
            mass=self.mass,
        )


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("nominal", "ideal LIP"),
        Scenario("lag", "ZMP lag T = 0.05 s", zmp_lag=0.05),
        Scenario("bias_pos", "COM error +0.01 m in x and y", com_bias=(0.01, 0.01)),
        Scenario("bias_neg", "COM error -0.01 m in x and y", com_bias=(-0.01, -0.01)),
        Scenario(
            "push_forward",
            "push 60 N x 0.1 s forward at t = 2.0 s",
            push=PushProfile(force=(60.0, 0.0), t_start=2.0, duration=0.1),
        ),
        Scenario(
            "push_lateral",
            "push 40 N x 0.1 s to the right (outwards) at t = 2.0 s",
            push=PushProfile(force=(0.0, -40.0), t_start=2.0, duration=0.1),
        ),
    )
}


def get_scenario(name: str) -> Scenario:
    """Look up a scenario by name; unknown names raise listing the valid ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise InvalidParameterError(
            "scenario", name, "one of " + ", ".join(SCENARIOS)
        ) from None

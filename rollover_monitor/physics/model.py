"""The rollover model: a tractor, one impact law per impact (C, E) and a list of effects."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from rollover_monitor.errors import ModelError
from rollover_monitor.physics.impacts import ElasticTyreImpact, HardImpact, SlidingRopsImpact, hard_rops
from rollover_monitor.tractor import Tractor

PHASES = {
    'A': 'tilting towards the static tipping point (cm not yet over the lower wheel edge)',
    'B': 'rotation about the lower wheel edge P1',
    'C': 'wheel-face impact: the axis moves from P1 to the upper wheel edge P2',
    'D': 'rotation about the upper wheel edge P2',
    'E': 'ROPS impact: the axis moves from P2 to the ROPS point P3',
    'F': 'rotation about the ROPS point P3',
}

#: Table 6.2 cases: name -> (description)
CASES = {
    'inelastic': 'hard wheel impact, hard ROPS impact (Table 6.2 row 1, case a)',
    'elastic': 'totally elastic tyres (ke = 1), hard ROPS impact (Table 6.2 row 2, case b)',
    'mixed': "tyre elasticity and sliding ROPS with friction from the tractor file (Table 6.2 row 3, case c)",
}


@dataclass(frozen=True)
class RolloverModel:
    """Planar lateral-rollover model, phases A-F (thesis chapter 5)."""

    tractor: Tractor
    wheel_impact: object = field(default_factory=HardImpact)
    rops_impact: object = field(default_factory=hard_rops)
    effects: tuple = ()
    sidewall: object = None      # physics.upset.TyreSidewall: an elastic tyre's fourth contact (simulate_upset only)

    @classmethod
    def preset(cls, tractor: Tractor, case: str = 'mixed') -> 'RolloverModel':
        """The model of one Table 6.2 case, coefficients from the tractor file."""
        imp = tractor.impact
        if case == 'inelastic':
            return cls(tractor, HardImpact(), hard_rops(imp.ground_absorption))
        if case == 'elastic':
            return cls(tractor, ElasticTyreImpact(ke=1.0), hard_rops(imp.ground_absorption))
        if case == 'mixed':
            return cls(tractor, ElasticTyreImpact(ke=imp.tyre_elasticity),
                       SlidingRopsImpact(mu=imp.rops_friction, ground_absorption=imp.ground_absorption))
        raise ModelError(f'unknown model case {case!r}; choose one of {", ".join(CASES)}')

    def with_effect(self, effect) -> 'RolloverModel':
        return replace(self, effects=self.effects + (effect,))

    def with_laws(self, wheel_impact=None, rops_impact=None) -> 'RolloverModel':
        return replace(self, wheel_impact=wheel_impact or self.wheel_impact,
                       rops_impact=rops_impact or self.rops_impact)

    @property
    def law_names(self) -> dict:
        return {'C': self.wheel_impact.name, 'E': self.rops_impact.name,
                'effects': [e.name for e in self.effects]}

"""Effects: extra physics acting during the free phases B, D, F of the time-domain model.

An effect is an object with a `name` and `torque(phase, phi, omega) -> float` (N*m about
the current pivot, positive = rolling downhill). The simulation integrates the work each
effect does and books it in the energy ledger under the effect's name, so an effect can be
added or refitted by name (the model-mismatch diagnosis builds on this).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ViscousRollDamping:
    """Viscous resistance to rolling (tyre and soil hysteresis): torque = -c * omega."""

    coefficient: float   # N*m*s/rad
    phases: str = 'ABDF'
    name: str = 'roll_damping'

    def torque(self, phase: str, phi: float, omega: float) -> float:
        return -self.coefficient * omega if phase in self.phases else 0.0

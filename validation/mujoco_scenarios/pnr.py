"""The point of no return of a dangerous run, found by re-simulating from its snapshots.

PNR: the latest time at which braking at 0.25 g with the wheels going straight (the engine's
counterfactual driver, ``engine.Drive.run(braking=True)``) still avoids the rollover. Found by
bracketing back from the rollover (2, 4, 8 ... s before it) until a braking run stays upright,
then ``BISECTIONS`` halvings of the bracket; each test restores the engine state saved at that
moment of the nominal run (every 20 ms), so the counterfactual sees exactly the nominal past.
"""
from __future__ import annotations

import math

import engine

BISECTIONS = 6


def _safe(drive: engine.Drive, snaps, t: float) -> bool:
    k = min(range(len(snaps)), key=lambda i: abs(snaps[i].t - t))
    drive.restore(snaps[k])
    _, rolled = drive.run(12.0, braking=True, record=False)
    return rolled is None


def point_of_no_return(drive: engine.Drive, snaps, rolled_s: float) -> tuple[float, int]:
    """(PNR time s, re-simulations used); 0.0 when even braking from the start rolls over."""
    sims = 0
    hi = rolled_s
    back = 2.0
    while True:
        lo = max(snaps[0].t, rolled_s - back)
        sims += 1
        if _safe(drive, snaps, lo):
            break
        hi = lo
        if lo <= snaps[0].t:
            return 0.0, sims
        back *= 2.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        sims += 1
        if _safe(drive, snaps, mid):
            lo = mid
        else:
            hi = mid
    return lo, sims


def hazard_time(truth, hazard) -> float:
    """When the hazard reaches the machine (s); 0 for hazards in plain view from the start."""
    if hazard is None:
        return 0.0
    _, x0, dx = hazard
    xs = truth['x'] + dx * __import__('numpy').cos(truth['yaw'])
    hit = (xs >= x0).nonzero()[0]
    return float(truth['t'][hit[0]]) if len(hit) else math.inf

"""The campaign's seeded draws: per trial a start state, a CM system, a sign and a time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["Kind", "Trial", "trials"]

#: What a campaign jumps: the velocity [m/s] or the position [m] of a CM system.
Kind = Literal["velocity", "position"]


@dataclass(frozen=True)
class Trial:
    """One seeded draw: the start state and where and when the jump hits.

    Attributes:
        index: the trial's number in its campaign.
        start_seed: seed of the start state (``initial_states(qcp, start_seed)``).
        system: the CM system jumped.
        time: when [s] (applied at the first tick at or after it).
        sign: +1 or −1, the jump's direction.
    """

    index: int
    start_seed: int
    system: str
    time: float
    sign: float

    def jump(self, magnitude: float, kind: Kind) -> StateJump:
        """Return this trial's jump of ``magnitude`` ([m/s] velocity or [m] position)."""
        size = self.sign * float(magnitude)
        if kind == "velocity":
            return StateJump(self.system, self.time, 0.0, size)
        return StateJump(self.system, self.time, size, 0.0)


def trials(qcp: QualitativeControlPlan, runs: int, seed: int) -> list[Trial]:
    """Draw the campaign's trials (without their jump times, see :func:`_timed`).

    The jump time is drawn as a fraction here and scaled by the trial's undisturbed run
    length in :func:`_timed`, so a jump always lands while the plan runs.

    Args:
        qcp: the plan; its ``cm_*`` systems are the ones jumped.
        runs: number of trials.
        seed: the campaign seed.

    Returns:
        The trials, ``time`` holding the fraction in [0, 1) of the run.

    Raises:
        ValueError: the plan has no ``cm_*`` system.
    """
    systems = sorted({a.system for a in qcp.activities.values() if a.system.startswith("cm_")})
    if not systems:
        raise ValueError(f"plan {qcp.plan_name!r} has no cm_* system to disturb")
    out = []
    for i in range(runs):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        start_seed = int(rng.integers(2**31))
        system = systems[int(rng.integers(len(systems)))]
        fraction = float(rng.uniform(0.0, 1.0))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        out.append(Trial(i, start_seed, system, fraction, sign))
    return out

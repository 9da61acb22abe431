"""Landings in foothold regions: where each step lands, chosen each tick, and the frames.

A plan with foothold regions (``QualitativeControlPlan.footholds``; ``docs/walking.md``,
"Foothold regions") lets landing ``j`` take any offset ``δ_j`` in its region ``R_j``
from its nominal point moved by the landings before it, ``Δ_{j−1}``. The dispatcher:

- **chooses** ``δ_j`` each tick of the swing, per axis (x and y independently: the
  systems are SISO), as the offset ``d ∈ R_j`` that keeps the most margin for the
  activities whose goal the region widened (the single support's centre of mass and the
  swing foot, ``region_of == j``) in their *nominal* sections at this tick, the state
  moved by ``−(d, 0)`` (:func:`chekhov_run.core.footholds.choose_offset`: exact, with
  hysteresis: 0 stays while every one of them is inside there, so an undisturbed walk
  lands at 0; once a state has left, the best offset each tick). Each such activity
  then steers towards its nominal goal moved by ``d`` when its state is inside its
  nominal section there, else in its own (region) tubes
  (:meth:`~chekhov_run.dispatch.running.RunningActivity.steer`);
- **fires** the landing only when every such activity is inside its nominal tube goal
  moved by one common ``d`` (:meth:`Landings.ready`; the offset moves there if it must):
  the handover to the activities of frame ``j``, moved by ``δ_j = d``, then starts inside
  their sections, as Theorem 1 needs;
- **records** at the landing event ``δ_j``, ``Δ_j = Δ_{j−1} + δ_j``, and where the swing
  foot measured (:meth:`Landings.land`): the foot must be in the region within its
  swing goal's tolerance, or the run aborts;
- **translates** every activity of frame ``j`` by ``Δ_j`` along its axis when it starts
  (:meth:`Landings.frame_offset`, ``RunningActivity.move_to``).

The frames move by the chosen offset, not the measured one: the swing foot lands within
its goal's tolerance (±1 cm in the gait) of where it was sent, as it does of a fixed
footprint, and the plan's double supports allow for that as they do today; moving them by
the measured landing would move an undisturbed walk's frames by millimetres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from chekhov_run.core.footholds import (
    best_offset,
    choose_offset,
    feasible_offsets,
    margin_at,
    offset_rows,
)
from chekhov_run.dispatch.records import LandingRecord
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.footholds import AXES

__all__ = ["Landings"]

Rows = tuple[np.ndarray, np.ndarray]


def _stack(rows: Sequence[Rows]) -> Rows:
    return np.concatenate([a for a, _ in rows]), np.concatenate([c for _, c in rows])


class Landings:
    """The run's landings: the offsets chosen and measured, each frame's translation.

    Args:
        qcp: the plan (its ``footholds``).
        activities: the run's activities, by name.
        tolerance: the dispatcher's containment slack [m].
    """

    def __init__(
        self,
        qcp: QualitativeControlPlan,
        activities: Mapping[str, RunningActivity],
        tolerance: float,
    ) -> None:
        self.footholds = qcp.footholds
        self.activities = activities
        self.tolerance = tolerance
        self.by_event = {f.landing: j for j, f in enumerate(self.footholds)}
        n = len(self.footholds)
        self.total: list[tuple[float, float]] = [(0.0, 0.0)] * n  # Δ_j once landed
        self.landed = [False] * n
        self.chosen = [[0.0, 0.0] for _ in range(n)]  # δ_j in force, per axis [m]
        self.moves = [0] * n
        self.records: list[LandingRecord] = []
        # Per activity steering towards a landing: the offset d, or None (its own tubes).
        self.steering: dict[str, float | None] = {}

    def frame_offset(self, name: str) -> float:
        """The landing offset activity ``name`` runs translated by, along its axis [m].

        ``Δ_j`` of its frame ``j`` (0 for frame 0, a system without an axis, or a landing
        that has not happened: validation puts the landing before the activity's start).
        """
        plan = self.activities[name].plan
        if plan.foothold < 0 or plan.axis < 0 or not self.landed[plan.foothold]:
            return 0.0
        return self.total[plan.foothold][plan.axis]

    def frame_members(self, event: str) -> list[str]:
        """The activities of the frame of landing ``event`` that move with it (none: no landing)."""
        j = self.by_event.get(event)
        if j is None:
            return []
        return [n for n, r in self.activities.items() if r.plan.foothold == j and r.plan.axis >= 0]

    def _set(self, j: int, axis: int, offset: float, names: Sequence[str]) -> None:
        if offset != self.chosen[j][axis]:
            self.chosen[j][axis] = offset
            self.moves[j] += 1
        for name in names:
            self.activities[name].landing = offset

    def _groups(self, names: Sequence[str]) -> dict[tuple[int, int], list[str]]:
        """The activities of ``names`` whose goal an unlanded region widens, by (j, axis)."""
        groups: dict[tuple[int, int], list[str]] = {}
        for name in names:
            plan = self.activities[name].plan
            j = plan.region_of
            if j >= 0 and plan.axis >= 0 and not self.landed[j]:
                groups.setdefault((j, plan.axis), []).append(name)
        return groups

    def choose(
        self,
        live: Sequence[str],
        target: Mapping[str, int],
        tick: int,
        states: Mapping[str, np.ndarray],
    ) -> None:
        """Choose each running landing's offset per axis at ``tick``; say how each steers.

        Per landing ``j`` and axis, with ``T − t`` ticks left:

        - **hold 0** while every member's state, moved by nothing, is inside its nominal
          section of this tick (an undisturbed walk lands at 0, as without regions);
        - **hold an offset** ``d ≠ 0`` while it stays good: the single support's end state
          predicted under its input in force, ``x_T = Φ((T − t)Δ) x + γ((T − t)Δ) v``
          (exact for a held setpoint), lies in its nominal goal moved by ``(d, 0)`` and the
          swing foot is inside its nominal section moved by ``(d, 0)`` (it can still get
          there), both within the tolerance;
        - else **move** to the offset whose moved nominal goal holds ``x_T`` deepest,
          among the offsets the swing foot can still reach (when none: the smallest
          margin of all the rows, as with the foot alone, is maximised).

        Why the end state and not the support's section: the nominal section moved by
        ``(d, 0)`` is the set that reaches the moved goal with the setpoint limits moved
        by ``d`` too, i.e. with the stance foot's ZMP range moved under a foot that does
        not move; that overstates what a moved landing saves by up to the whole range.
        The end state under the input in force uses the real limits. The support steers
        in its nominal tube only at offset 0 (exact there), else in its own (region)
        tubes, which hold every landing of the region (Theorem 1); the swing foot steers
        towards the chosen landing while its state is inside its nominal section there.
        """
        self.steering.clear()
        for (j, axis), names in self._groups(live).items():
            swings = set(self.footholds[j].swing)
            foot: dict[str, Rows] = {}  # the swing foot's: can it still get to d
            here: dict[str, Rows] = {}  # every member's section at this tick
            end: list[Rows] = []  # the single support's predicted end state in G + d
            for name in names:
                r = self.activities[name]
                left = target.get(r.plan.finish, -1) - tick
                if not 0 <= left <= r.plan.n_steps:
                    continue
                sections, tube = r.nominal.sections, r.nominal_tube()
                x = states[r.plan.system]
                here[name] = offset_rows(
                    sections.normals[tube, left], sections.offsets[tube, left], x
                )
                if name in swings:
                    foot[name] = here[name]
                    continue
                x_end = self._end_state(r, x, left)
                if x_end is None:
                    end.append(here[name])  # no input in force yet: its section
                else:
                    normals, offsets = r.nominal.goals[tube]
                    end.append(offset_rows(normals, offsets, x_end))
            if not here:
                continue
            lo, hi = self.footholds[j].region[axis]
            offset = self._choice(j, axis, lo, hi, here, foot, end)
            if offset != 0.0:
                self.widen(names[0])
            self._set(j, axis, offset, names)
            for name, (a_m, c_m) in here.items():
                inside = margin_at(a_m, c_m, offset) >= -self.tolerance
                steer = inside and (name in swings or offset == 0.0)
                self.steering[name] = offset if steer else None

    def widen(self, name: str) -> bool:
        """Widen activity ``name``'s landing group into its region tubes; True if it widened.

        The group: the activities on its axis whose goal the same unlanded region widened
        (the single support's CM and the swing foot), so that one offset serves them all.
        """
        plan = self.activities[name].plan
        j = plan.region_of
        if j < 0 or plan.axis < 0 or self.landed[j] or self.activities[name].widened:
            return False
        for other in self.activities.values():
            if other.plan.region_of == j and other.plan.axis == plan.axis and other.active:
                other.widen()
        return True

    def _end_state(self, r: RunningActivity, x: np.ndarray, left: int) -> np.ndarray | None:
        """Where the held input ``v`` takes ``x``: ``Φ(left·Δ) x + γ(left·Δ) v`` (None: no v)."""
        v = r.v_applied
        if not math.isfinite(v):
            return None
        g = r.geometry
        return g.phi[left] @ x + g.gamma[left] * v

    def _choice(
        self,
        j: int,
        axis: int,
        lo: float,
        hi: float,
        here: Mapping[str, Rows],
        foot: Mapping[str, Rows],
        end: Sequence[Rows],
    ) -> float:
        """The offset of landing ``j`` along ``axis`` this tick (:meth:`choose`'s rule)."""
        tol = self.tolerance
        current = min(max(self.chosen[j][axis], lo), hi)
        a_h, c_h = _stack(list(here.values()))
        if current == 0.0 and margin_at(a_h, c_h, 0.0) >= -tol:
            return 0.0
        reach = feasible_offsets(_stack(list(foot.values())), lo, hi, tol) if foot else (lo, hi)
        if not end:  # no single support on this axis: the members' sections alone
            return choose_offset(a_h, c_h, lo, hi, current, -tol, hold=False).offset
        a_e, c_e = _stack(list(end))
        held = margin_at(a_e, c_e, current)
        if reach is not None and reach[0] <= current <= reach[1] and held >= -tol:
            return current
        if reach is None:  # the foot can reach no landing: the smallest margin of all
            a_all, c_all = _stack([*foot.values(), (a_e, c_e)])
            return choose_offset(a_all, c_all, lo, hi, current, -tol, hold=False).offset
        best, margin = best_offset(a_e, c_e, reach[0], reach[1])
        return best if margin > held or not reach[0] <= current <= reach[1] else current

    def ready(
        self,
        event: str,
        members: Sequence[str],
        tubes: Mapping[str, int],
        states: Mapping[str, np.ndarray],
    ) -> bool:
        """Whether landing ``event`` may happen now: one offset puts every member home.

        Every finishing activity whose goal its region widened must be inside its nominal
        tube goal (of tube ``tubes[name]``) moved by one common offset ``d`` per axis:
        0 while it serves; for a landing that has moved, the offset where the smallest
        margin of them all is largest (the swing foot's goal centred as near the foot as
        the centre of mass allows: the frames then move where the foot is); else the best
        in the region (which then is in force). An event that is no landing is always
        ready.
        """
        j = self.by_event.get(event)
        if j is None or self.landed[j]:
            return True
        moves: list[tuple[int, float, list[str]]] = []
        for (k, axis), names in self._groups(members).items():
            if k != j:
                continue
            rows = []
            for name in names:
                r = self.activities[name]
                goals = r.nominal.goals
                normals, offsets = goals[min(tubes.get(name, r.tube), len(goals) - 1)]
                rows.append(offset_rows(normals, offsets, states[r.plan.system]))
            a, c = _stack(rows)
            held = margin_at(a, c, self.chosen[j][axis])
            if held >= -self.tolerance and self.chosen[j][axis] == 0.0:
                continue
            lo, hi = self.footholds[j].region[axis]
            best, margin = best_offset(a, c, lo, hi)
            if held >= -self.tolerance and not margin > held:
                continue
            if margin < -self.tolerance:
                return False
            # A moved landing lands where every member is deepest in its goal: the swing
            # foot's goal centred nearest the foot, so the frames move where it is.
            moves.append((axis, best, names))
        for axis, best, names in moves:
            self._set(j, axis, best, names)
        return True

    def land(
        self, event: str, time: float, states: Mapping[str, np.ndarray]
    ) -> LandingRecord | None:
        """Record landing ``event`` at ``time`` [s]: ``δ_j``, ``Δ_j``, the foot measured.

        Returns:
            The record (``inside`` False: the swing foot is outside its region by more
            than its goal's tolerance, a violation), or None when ``event`` is no landing.
        """
        j = self.by_event.get(event)
        if j is None or self.landed[j]:
            return None
        foothold = self.footholds[j]
        base = self.total[j - 1] if j > 0 else (0.0, 0.0)
        measured = [math.nan, math.nan]
        tolerance = [0.0, 0.0]
        for name in foothold.swing:
            r = self.activities[name]
            axis = r.plan.axis
            if axis < 0:
                continue
            goal = r.plan.nominal_tube_goals[0] if r.plan.nominal_shape >= 0 else r.plan.goal
            lo, hi = float(goal[:, 0].min()), float(goal[:, 0].max())
            measured[axis] = float(states[r.plan.system][0]) - (0.5 * (lo + hi) + r.offset)
            tolerance[axis] = 0.5 * (hi - lo)
        inside = all(
            math.isnan(measured[k])
            or foothold.region[k][0] - tolerance[k] - self.tolerance
            <= measured[k]
            <= foothold.region[k][1] + tolerance[k] + self.tolerance
            for k in (0, 1)
        )
        offset = (self.chosen[j][0], self.chosen[j][1])
        total = (base[0] + offset[0], base[1] + offset[1])
        self.total[j] = total
        self.landed[j] = True
        record = LandingRecord(
            foothold=foothold.name,
            event=event,
            time=time,
            offset=offset,
            measured=(measured[0], measured[1]),
            total=total,
            region=foothold.region,
            tolerance=(tolerance[0], tolerance[1]),
            inside=inside,
            moves=self.moves[j],
        )
        self.records.append(record)
        return record

    def violation(self, record: LandingRecord) -> str:
        """The abort message of a landing outside its region (``record.inside`` False)."""
        parts = []
        for k, axis in enumerate(AXES):
            lo, hi = record.region[k]
            value, tol = record.measured[k], record.tolerance[k]
            if not math.isnan(value) and not lo - tol <= value <= hi + tol:
                parts.append(
                    f"{value * 100:+.1f} cm in {axis}, outside [{lo * 100:+.1f}, "
                    f"{hi * 100:+.1f}] cm ± {tol * 100:.1f} cm"
                )
        return (
            f"{record.foothold}: the swing foot landed at {record.event} "
            + "; ".join(parts)
            + " from its nominal point"
        )

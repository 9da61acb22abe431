"""Capture steps: where and when a swing foot lands so that the capture point can be held.

The LIPM ``c̈ = ω² (c − p)`` has the capture point ``ξ = c + ċ/ω`` [m], which moves as
``ξ' = ω (ξ − p)``: with the CoP ``p`` held still on a stance foot,

    ξ(t) = p + (ξ₀ − p) e^{ω t}.

The robot can stop over a support polygon ``S`` exactly when ξ lies in ``S`` (the CoP can
then be put beyond ξ and pull it back); outside, it diverges. A **capture step** puts a
swing sole where ξ will be when it lands, so that the new double support contains it:

    T       = min {T : T_min + |x_land(T) − x_swing| / v_swing ≤ T}   (the swing's reach)
    ξ_T     = p + (ξ₀ − p) e^{ω T},   p = proj(ξ₀, stance sole)   (the best brake meanwhile)
    x_land  = clip(ξ_T + b · u, reach)                       (the step-placement law)

``u`` is the unit vector from the stance sole's centre to ξ_T, ``b`` [m] the offset that
puts ξ_T inside the landing sole, on its stance side; ``clip`` keeps the step within the
leg's reach (``|Δx| ≤ reach_forward`` from the stance sole's centre, the lateral spacing
between ``width_min``, feet not crossing, and ``width_max``), or for a **cross-over** in
front of or behind the stance sole (``|Δx| ≥`` the soles' half lengths and a clearance)
down to ``−cross_reach`` past its centre. ``T`` and ``x_land`` depend on each other;
:func:`plan_step` takes the earliest ``T`` the sole can make (the sooner it lands, the
less ξ diverges). The bounds are the robot's size times :class:`StepScale` (its CM
height, its ω, its soles: :meth:`StepLimits.of_robot`).

The feet's yaw is taken as zero (the straight walks): "lateral" is world ``y``.
Everything here is pure geometry; :mod:`chekhov_run.plants.biped.recovery` runs it on the
plant. ``docs/biped.md`` ("Capture steps") gives the bound this implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from chekhov_run.core.geometry import convex_hull, halfplanes, margin
from chekhov_run.dispatch.records import CaptureStepReport
from chekhov_run.plants.base import Gains, Legged, Plant
from chekhov_run.plants.biped.support import project_to_polygon, shrink_polygon

if TYPE_CHECKING:
    from chekhov_run.plants.biped.config import BipedConfig

__all__ = [
    "MAX_STEPS",
    "CaptureStepper",
    "StepLimits",
    "StepPlan",
    "StepScale",
    "Stepping",
    "capture_margin",
    "capture_point",
    "cross_gap",
    "cross_y_start",
    "landing_point",
    "min_jerk",
    "plan_step",
    "predict_capture_point",
    "step_distance",
    "swing_duration",
    "swing_profile",
]

#: How long the ``stand`` landing of a swing foot where it is takes, for the decision to
#: step at an abort in single support: ``LAND_TIME [s] + height / LAND_SPEED [m/s]``
#: (measured: ~70 ms from a sole just lifted; from 4.5 cm up, ~0.2 s).
LAND_TIME = 0.07
LAND_SPEED = 0.25
#: The swing's apex at this fraction of its time; the landing re-planned until ``REPLAN``
#: (the sole then has 16 % of its move behind it, min-jerk). Later, a moved target jerks
#: the leg (the setpoint jumps by the move times the share done, 84 % at 0.7), and the
#: leg's reaction (23 % of the mass thrown sideways) throws ξ further out, which moves the
#: target further: measured on seed 777, ξ ran 0.1 m out in 0.1 s as the sole swept 0.3 m
#: sideways, and the cross-overs ended at the full reach (0.7 until 2026-12-24).
APEX_AT = 0.4
REPLAN = 0.3
#: Double support is commanded at this fraction of the swing (the plant's landing
#: damps the sole from its first contact on), and the descent aims ``SINK`` [m] deeper
#: than the landing depth, so the sole meets the floor still moving down rather than
#: creeping onto it (measured: 0.16 s late when it aimed at the floor at rest).
LAND_AT = 0.75
SINK = 0.02
#: [s] the grid of the swing time's search (:func:`plan_step`).
SEARCH_STEP = 0.01
#: [m] a step is taken only when its ξ_T lands no further than this outside the support
#: shrunk by the hold margin, and deeper than standing's (by ``TIE``): a step that does
#: not catch ξ only spends the time standing has.
STEP_TOLERANCE = 0.03
#: [m] two feet's steps whose ξ_T margins differ by less are as good: the quicker is taken.
TIE = 0.005
#: Control steps between two checks for a step while ξ is outside the hold region.
CHECK_EVERY = 10
#: At most this many capture steps after an abort. A push onto the loaded foot's outer
#: side takes three or more: the cross-over lands in front of or behind the stance sole,
#: so the new support's edge passes inside a capture point beside it; the second step
#: (the loaded foot, now the inner one) is bounded by the forward reach; the third widens
#: the stance (measured: seed 20261216, docs/biped.md). With three (until 2026-12-25),
#: ξ was still 0–14 cm outside the support after the third landing in 6 of seed 27182's
#: 11 falls, and the robot stood there until it fell 0.7–1.5 s later; a fourth and a
#: fifth step catch 3 of them (docs/robustness.md, "Up to six steps, a 1.5 cm hold
#: margin").
MAX_STEPS = 6
#: A cross-over's sole moves along x over [0, CROSS_X_END] of its swing and along y over
#: [CROSS_Y_START, 1] (:func:`swing_profile`): it is past the stance sole's end before
#: it passes it sideways.
CROSS_X_END = 0.6
CROSS_Y_START = 0.3


#: Earth's gravity [m/s²], to turn the plant's LIPM gain ``−g / z_c`` into its CM height.
GRAVITY = 9.81


@dataclass(frozen=True)
class StepScale:
    """A capture step's bounds as multiples of the robot's size: its CM height ``z_c``.

    Dynamic similarity (the Froude scaling of legged locomotion): two robots of the same
    shape at CM heights ``z_c`` step alike when lengths go as ``z_c``, times as
    ``1/ω = √(z_c / g)`` and speeds as ``√(g z_c)``. The factors are the home biped's
    tuned limits divided by its ``z_c`` (0.30 m of forward reach at 0.735 m: 0.41, ...);
    :meth:`StepLimits.of_robot` applies them to a robot's ``z_c`` and sole width, so no
    robot's dimensions are written here.

    Attributes:
        reach_forward: ``|Δx|`` of the landing from the stance sole's centre [z_c].
        lateral_gap: the least gap between the soles, sideways, of a step on the swing
            foot's own side [z_c] (``width_min`` = sole width + this).
        width_max: the widest lateral spacing of the sole centres [z_c].
        cross_reach: how far a cross-over lands past the stance sole's centre [z_c].
        offset: ``b`` [z_c]; offsets: the larger ones tried [z_c].
        swing_min: the shortest swing [1/ω]; swing_max: the longest planned [1/ω].
        swing_speed: the sole's mean horizontal speed [√(g z_c)].
        lift: the swing's apex above the floor [z_c].
    """

    reach_forward: float = 0.41
    lateral_gap: float = 0.082
    width_max: float = 0.57
    cross_reach: float = 0.34
    offset: float = 0.027
    offsets: tuple[float, ...] = (0.068, 0.109, 0.163)
    swing_min: float = 0.55
    swing_max: float = 2.9
    swing_speed: float = 0.745
    lift: float = 0.054


@dataclass(frozen=True)
class StepLimits:
    """What bounds a capture step: leg reach, swing timing, margins.

    Made for a robot by :meth:`of_robot` (its CM height and soles, :class:`StepScale`).

    Attributes:
        reach_forward: ``|x_land − x_stance|`` at most [m].
        width_min: lateral spacing of the sole centres at least [m] (the sole's width and
            a gap: no crossing).
        width_max: lateral spacing at most [m].
        offset: ``b``, how far beyond ξ_T the landing sole's centre goes [m], at least.
        offsets: the larger ``b`` tried besides [m]: a step ahead along the stance foot
            (its side taken by the no-crossing bound) holds ξ_T only when it goes further
            than ξ_T (the hull's edge from the stance sole's outer front corner then passes
            outside ξ_T).
        swing_min: the shortest swing, lift and landing [s].
        swing_speed: the sole's mean horizontal speed over a swing beyond that [m/s].
        swing_max: the longest swing planned [s].
        lift: apex of the swing sole above the floor [m].
        hold_margin: ξ may be held over a support polygon shrunk by this much [m]; beyond,
            the recovery steps. The ZMP margin the recovery sets while it may step
            (``recovery.STEP_ZMP_MARGIN``, 5 mm) plus ~1 cm for the model errors' CM
            offset and sensing: 1.5 cm (2.5 cm until 2026-12-25, from the plan's 1.5 cm
            ZMP margin, which is not the one in force: ξ 1–2 cm inside a sole's edge,
            which the CoP can still hold, then set off a cross-over whose swing threw ξ
            out, seed 27182's trials 44 and 3).
        stance_margin: the CoP stays this far inside a stance sole [m] (the plant's
            single-support ZMP margin), for the prediction of ξ.
        cross_reach: how far a **cross-over** step may land past the stance sole's centre,
            to its other side [m] (0: no cross-over). It crosses in front of or behind the
            stance sole, ``|Δx| ≥ (l_stance + l_swing)/2 + clearance`` (the soles' lengths
            along x), so that the soles keep ``clearance`` between them.
        clearance: the least gap between the soles of a cross-over step [m].
    """

    reach_forward: float
    width_min: float
    width_max: float
    offset: float
    offsets: tuple[float, ...]
    swing_min: float
    swing_speed: float
    swing_max: float
    lift: float
    hold_margin: float = 0.015
    stance_margin: float = 0.01
    cross_reach: float = 0.0
    clearance: float = 0.02

    @classmethod
    def of_robot(
        cls, cm_height: float, sole_width: float, scale: StepScale | None = None, **given: float
    ) -> StepLimits:
        """The limits of a robot: :class:`StepScale` times its size.

        Args:
            cm_height: z_c, the CM's height above the soles [m].
            sole_width: the stance soles' width [m].
            scale: the factors (default :class:`StepScale`).
            given: fields set as they are (e.g. ``cross_reach=0``: no cross-over).
        """
        k = scale or StepScale()
        z = cm_height
        omega = math.sqrt(GRAVITY / z)
        fields: dict[str, Any] = {
            "reach_forward": k.reach_forward * z,
            "width_min": sole_width + k.lateral_gap * z,
            "width_max": k.width_max * z,
            "cross_reach": k.cross_reach * z,
            "offset": k.offset * z,
            "offsets": tuple(b * z for b in k.offsets),
            "swing_min": k.swing_min / omega,
            "swing_max": k.swing_max / omega,
            "swing_speed": k.swing_speed * math.sqrt(GRAVITY * z),
            "lift": k.lift * z,
        }
        fields.update(given)
        return cls(**fields)


@dataclass(frozen=True)
class StepPlan:
    """A planned capture step.

    Attributes:
        landing: where the swing sole's centre lands, (x, y) [m].
        duration: the swing's time ``T`` [s].
        capture_point: ξ_T, where the capture point is predicted at the landing [m].
        margin: ξ_T's distance inside the new support shrunk by the hold margin [m]
            (< 0: outside: the step alone does not catch it).
        offset: the law's ``b`` it was planned with [m].
        cross: 0 for a step on the swing foot's own side; +1 (−1) for a cross-over in
            front of (behind) the stance sole.
    """

    landing: np.ndarray
    duration: float
    capture_point: np.ndarray
    margin: float
    offset: float
    cross: int = 0


def predict_capture_point(
    xi: npt.ArrayLike, cop: npt.ArrayLike, omega: float, t: float
) -> np.ndarray:
    """Return ``ξ(t) = p + (ξ₀ − p) e^{ω t}`` [m]: ξ after ``t`` [s] at the CoP ``p``."""
    p = np.asarray(cop, dtype=float)
    return p + (np.asarray(xi, dtype=float) - p) * math.exp(omega * t)


def landing_point(
    xi: npt.ArrayLike,
    stance_sole: npt.ArrayLike,
    side: int,
    limits: StepLimits,
    offset: float | None = None,
    cross: int = 0,
    cross_gap: float = 0.0,
) -> np.ndarray:
    """The step-placement law: where the swing sole lands for a capture point ``ξ`` [m].

    ``x_land = clip(ξ + b u, reach)``, ``u = (ξ − s) / |ξ − s|`` from the stance sole's
    centre ``s``: forward ``|Δx| ≤ reach_forward``, lateral ``side · Δy`` in
    ``[width_min, width_max]``. A cross-over (``cross`` = ±1) lands in front of (behind)
    the stance sole, ``cross · Δx`` in ``[cross_gap, reach_forward]``, and may pass it:
    ``side · Δy`` in ``[−cross_reach, width_max]``.

    Args:
        xi: the capture point at the landing, (x, y) [m].
        stance_sole: the stance sole's centre, (x, y) [m].
        side: +1 when the swing foot is the left one (it lands at larger y), −1 the right.
        limits: reach and offset.
        offset: ``b`` [m]; None: ``limits.offset``.
        cross: 0, or +1 / −1 for a cross-over in front of / behind the stance sole.
        cross_gap: a cross-over's least ``|Δx|`` [m] (the soles' half lengths and the
            clearance).

    Returns:
        The landing point of the swing sole's centre, (x, y) [m].
    """
    b = limits.offset if offset is None else offset
    s = np.asarray(stance_sole, dtype=float)
    d = np.asarray(xi, dtype=float) - s
    norm = float(np.hypot(*d))
    target = d + (b * d / norm if norm > 1e-9 else 0.0)
    if cross == 0:
        dx = min(max(float(target[0]), -limits.reach_forward), limits.reach_forward)
        inner = limits.width_min
    else:
        gap = min(cross_gap, limits.reach_forward)
        dx = cross * min(max(cross * float(target[0]), gap), limits.reach_forward)
        inner = -limits.cross_reach
    dy = side * min(max(side * float(target[1]), inner), limits.width_max)
    return s + np.array([dx, dy])


def cross_gap(
    stance_corners: npt.ArrayLike, swing_corners: npt.ArrayLike, clearance: float
) -> float:
    """A cross-over's least ``|Δx|`` of the sole centres [m].

    Half of each sole's length along x, plus ``clearance`` (the feet's yaw taken as zero).
    """
    stance = np.asarray(stance_corners, dtype=float)
    swing = np.asarray(swing_corners, dtype=float)
    return float(np.ptp(stance[:, 0]) + np.ptp(swing[:, 0])) / 2.0 + clearance


def step_distance(start: npt.ArrayLike, landing: npt.ArrayLike, cross: int) -> float:
    """The swing sole's horizontal path from ``start`` to ``landing`` [m].

    Straight, or for a cross-over ``|Δx| + |Δy|`` (its x leads and its y follows,
    :func:`swing_profile`).
    """
    d = np.asarray(landing, dtype=float) - np.asarray(start, dtype=float)
    return float(abs(d[0]) + abs(d[1])) if cross else float(np.hypot(*d))


def swing_duration(distance: float, limits: StepLimits) -> float:
    """The swing's time for a horizontal ``distance`` [m]: ``T_min + d / v_swing`` [s]."""
    return limits.swing_min + distance / limits.swing_speed


def capture_margin(
    xi: npt.ArrayLike, stance_corners: npt.ArrayLike, swing_corners: npt.ArrayLike, hold: float
) -> float:
    """ξ's distance inside both soles' support shrunk by ``hold`` [m] (< 0 outside)."""
    hull = convex_hull(np.vstack([stance_corners, swing_corners]))
    normals, offsets = halfplanes(shrink_polygon(hull, hold))
    return margin(normals, offsets, xi)


def plan_step(
    xi: npt.ArrayLike,
    stance_corners: npt.ArrayLike,
    swing_corners: npt.ArrayLike,
    side: int,
    omega: float,
    limits: StepLimits,
    *,
    elapsed: float = 0.0,
    duration: float | None = None,
    offset: float | None = None,
    cross: int | None = None,
) -> StepPlan:
    """Plan a capture step from the capture point and both soles' corners.

    The CoP meanwhile is ``p = proj(ξ, stance sole shrunk by stance_margin)``. The swing's
    time ``T`` is the earliest (in ``SEARCH_STEP`` [s] from ``swing_min`` to ``swing_max``)
    at which the sole reaches the landing :func:`landing_point` of ξ_T in time,
    ``swing_duration(step_distance(x_swing, x_land)) ≤ T``: the sooner it lands, the less
    ξ diverges. Of the offsets ``b`` in ``limits.offsets`` and the kinds (own side, and
    with ``cross_reach`` > 0 a cross-over in front and behind), the one whose ξ_T lies
    deepest in the new support (within ``TIE``: the quicker). Re-planned on a running
    swing (``elapsed`` [s] of a fixed ``duration``, its ``offset`` and ``cross``), the
    remaining time is used.

    Args:
        xi: the capture point now, (x, y) [m].
        stance_corners: the stance sole's corners, (k, 2) [m].
        swing_corners: the swing sole's corners where it is, (k, 2) [m] (their mean is
            the sole's centre).
        side: +1 for a left swing foot, −1 for a right one.
        omega: ``√(g / z_c)`` [1/s].
        limits: the step's bounds.
        elapsed: time since the swing began [s] (0: not begun).
        duration: the swing's time once fixed [s] (None: from the reach).
        offset: the offset once fixed [m] (None: the best of ``limits.offsets``).
        cross: the kind once fixed (0, ±1; None: the best).

    Returns:
        The plan.
    """
    stance = np.asarray(stance_corners, dtype=float)
    swing = np.asarray(swing_corners, dtype=float)
    cop = project_to_polygon(xi, shrink_polygon(convex_hull(stance), limits.stance_margin))
    stance_sole = stance.mean(axis=0)
    swing_sole = swing.mean(axis=0)
    gap = cross_gap(stance, swing, limits.clearance)

    def aim(total: float, b: float, kind: int) -> tuple[np.ndarray, np.ndarray]:
        xi_t = predict_capture_point(xi, cop, omega, max(total - elapsed, 0.0))
        return xi_t, landing_point(xi_t, stance_sole, side, limits, b, kind, gap)

    def plan(b: float, kind: int) -> StepPlan:
        if duration is None:
            # The earliest landing the sole can reach in time: T_min + d(T)/v ≤ T.
            total = limits.swing_min
            while total < limits.swing_max:
                xi_t, landing = aim(total, b, kind)
                if swing_duration(step_distance(swing_sole, landing, kind), limits) <= total:
                    break
                total += SEARCH_STEP
        else:
            total = duration
        xi_t, landing = aim(total, b, kind)
        landed = swing + (landing - swing_sole)
        room = capture_margin(xi_t, stance, landed, limits.hold_margin)
        return StepPlan(landing, total, xi_t, room, b, kind)

    offsets = (limits.offset, *limits.offsets) if offset is None else (offset,)
    if cross is not None:
        kinds: tuple[int, ...] = (cross,)
    else:
        kinds = (0, 1, -1) if limits.cross_reach > 0.0 else (0,)
    best: StepPlan | None = None
    for kind in kinds:
        for b in offsets:
            other = plan(b, kind)
            if best is None or _better(other, best):
                best = other
    assert best is not None
    return best


def _better(plan: StepPlan, than: StepPlan) -> bool:
    """Whether ``plan`` keeps ξ_T deeper than ``than`` (by ``TIE``), or as deep and sooner."""
    if abs(plan.margin - than.margin) <= TIE:
        return plan.duration < than.duration
    return plan.margin > than.margin


def min_jerk(s: float) -> tuple[float, float]:
    """The minimum-jerk profile ``(10s³ − 15s⁴ + 6s⁵, its derivative)`` at ``s`` in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2


def swing_profile(s: float, cross: int, y_start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The swing sole's share of its horizontal move at ``s`` = t/T, and its rate d/ds.

    Straight (``cross`` 0): :func:`min_jerk` on both axes. A cross-over: x leads (its
    move done by ``CROSS_X_END``), y follows from ``y_start`` (:func:`cross_y_start`), so
    that the sole passes the stance sole once it is in front of (behind) it.

    Returns:
        ``(share_x, share_y)`` in [0, 1] and their derivatives with respect to ``s``.
    """
    if cross == 0:
        pos, rate = min_jerk(s)
        return np.array([pos, pos]), np.array([rate, rate])
    x, x_rate = min_jerk(s / CROSS_X_END)
    y, y_rate = min_jerk((s - y_start) / (1.0 - y_start))
    return np.array([x, y]), np.array([x_rate / CROSS_X_END, y_rate / (1.0 - y_start)])


def cross_y_start(
    start_x: float, target_x: float, stance_x: float, cross: int, gap: float
) -> float:
    """When a cross-over's sideways move may begin, as a share of its swing.

    The first ``s`` (in steps of 0.02, at most ``CROSS_Y_START``) at which the sole's x
    on :func:`swing_profile` lies ``gap`` [m] in front of (``cross`` +1) or behind (−1)
    the stance sole's centre ``stance_x`` [m]: 0 when it is there already.
    """
    for k in range(round(CROSS_Y_START / 0.02)):
        s = 0.02 * k
        x = start_x + (target_x - start_x) * min_jerk(s / CROSS_X_END)[0]
        if cross * (x - stance_x) >= gap:
            return s
    return CROSS_Y_START


@runtime_checkable
class Stepping(Legged, Protocol):
    """A legged plant a capture step can be planned on: its soles' corners and support."""

    def sole_corners(self, foot: str) -> np.ndarray:
        """Measured sole corners of ``foot`` in the world [m], (k, 2)."""
        ...

    def support_polygon(self, margin: float = 0.0) -> np.ndarray:
        """The base of support of the stance feet shrunk by ``margin`` [m], (k, 2), CCW."""
        ...

    def set_zmp_margins(self, double: float, single: float) -> None:
        """Set the ZMP polygon's inward margins [m] in double and single support."""
        ...

    @property
    def config(self) -> BipedConfig:
        """The plant's settings (its swing feet's default gains)."""
        ...


def capture_point(plant: Plant, omega: float) -> np.ndarray:
    """Return the measured ``ξ = c + ċ/ω`` [m], (x, y)."""
    x, y = plant.state("cm_x"), plant.state("cm_y")
    return np.array([x.y + x.yd / omega, y.y + y.yd / omega])


def _other(foot: str) -> Literal["left", "right"]:
    return "right" if foot == "left" else "left"


@dataclass
class _Swing:
    """A capture step under way (the stepper's own state)."""

    foot: str
    start_time: float  # [s]
    duration: float  # [s]
    start: np.ndarray  # the sole's (x, y) at the start [m]
    height: float  # the sole above the floor at the start [m]
    floor: float  # the stance sole's height [m]
    decided: np.ndarray  # ξ when the step was decided [m]
    target: np.ndarray  # [m]
    predicted: np.ndarray  # [m]
    offset: float  # the law's b [m]
    cross: int  # 0, or ±1: a cross-over in front of / behind the stance sole
    y_start: float = 0.0  # a cross-over's sideways move begins at this share of the swing
    landing: bool = False  # double support commanded


class CaptureStepper:
    """Take up to ``max_steps`` capture steps on a plant after an abort, then leave it standing.

    Called once per control step before the plant advances (:meth:`tick`); it commands the
    support mode and the swing foot's channels; the CM channels stay the recovery's
    (the capture-point law over the stance feet, :mod:`~chekhov_run.plants.biped.recovery`).

    - At the abort in single support (:meth:`begin`): if ξ predicted ``LAND_TIME`` after
      the abort (the CoP braking on the stance sole meanwhile) lies in the double support
      with the swing sole set down where it is (shrunk by ``hold_margin``), nothing is
      taken over (``stand`` lands it). Otherwise the airborne foot makes a capture step.
    - In double support, every tick: if ξ leaves the support shrunk by ``hold_margin``,
      the foot whose step keeps ξ_T deepest inside the new support (ties: the quicker)
      lifts and steps (:func:`plan_step`).
    - A swing: the sole follows a minimum-jerk path from where it was to the landing
      (re-planned each tick from the measured ξ until ``REPLAN`` of the swing), rising to
      ``lift`` at ``APEX_AT`` and descending to ``landing_depth`` below the floor; at the
      swing's end double support is commanded and the plant's landing confirms it.

    Args:
        plant: the plant the dispatcher left.
        omega: ``√(g / z_c)`` [1/s].
        limits: the step's bounds.
        foot_gains: PD gains of the swing sole's channels.
        landing_depth: how far below the stance sole the landing aims [m].
        max_steps: at most this many steps.

    Attributes:
        steps: the steps taken so far, as reported.
    """

    def __init__(
        self,
        plant: Stepping,
        omega: float,
        limits: StepLimits,
        foot_gains: Gains,
        landing_depth: float,
        max_steps: int = MAX_STEPS,
    ) -> None:
        self.plant = plant
        self.omega = omega
        self.limits = limits
        self.foot_gains = foot_gains
        self.landing_depth = landing_depth
        self.max_steps = max_steps
        self.steps: list[CaptureStepReport] = []
        self._swing: _Swing | None = None
        self._ticks = 0  # control steps in double support, for CHECK_EVERY

    def begin(self) -> bool:
        """At the abort: step with the airborne foot if landing it where it is will not hold ξ.

        Returns:
            Whether a step began (else the caller sets the swing foot down where it is).
        """
        return self._step_from_single()

    def _step_from_single(self) -> bool:
        """In single support, no capture step under way: step if landing here will not do."""
        plant = self.plant
        stance = plant.support
        if stance == "double":
            return False
        swing = _other(stance)
        xi = capture_point(plant, self.omega)
        stance_corners = plant.sole_corners(stance)
        sole = shrink_polygon(convex_hull(stance_corners), self.limits.stance_margin)
        height = plant.state(f"{swing}_foot_z").y - plant.state(f"{stance}_foot_z").y
        land = LAND_TIME + max(height, 0.0) / LAND_SPEED
        xi_land = predict_capture_point(xi, project_to_polygon(xi, sole), self.omega, land)
        room = capture_margin(
            xi_land, stance_corners, plant.sole_corners(swing), self.limits.hold_margin
        )
        if room >= 0.0:
            return False  # setting it down where it is holds ξ: stand
        plan = self._plan(swing, xi)
        if plan.margin <= room + TIE:
            return False  # the step does no better than setting it down here
        self._start(swing, xi, plan)
        return True

    def tick(self) -> None:
        """One control step: watch ξ in double support, or drive the swing under way."""
        if self._swing is not None:
            self._drive(self._swing)
            return
        plant = self.plant
        if len(self.steps) >= self.max_steps:
            return
        self._ticks += 1
        if self._ticks % CHECK_EVERY:
            return
        if plant.support != "double":
            # The swing foot is being set down where it is (stand's landing); the push
            # may still act: step with it instead if that no longer holds ξ.
            self._step_from_single()
            return
        xi = capture_point(plant, self.omega)
        hold = halfplanes(plant.support_polygon(self.limits.hold_margin))
        if margin(*hold, xi) >= 0.0:
            return
        # Standing meanwhile: the CoP on the support's edge nearest ξ.
        cop = project_to_polygon(xi, plant.support_polygon(self.limits.stance_margin))
        chosen: tuple[str, StepPlan] | None = None
        for foot in ("left", "right"):
            plan = self._plan(foot, xi)
            stand = margin(*hold, predict_capture_point(xi, cop, self.omega, plan.duration))
            # A step that does not catch ξ is still taken when standing would let ξ leave
            # the support itself: it lands nearer, and the next step starts from there.
            lost = stand < -self.limits.hold_margin
            if not ((plan.margin >= -STEP_TOLERANCE or lost) and plan.margin > stand + TIE):
                continue  # no better than standing over the same time
            if chosen is None or _better(plan, chosen[1]):
                chosen = foot, plan
        if chosen is not None:
            self._start(chosen[0], xi, chosen[1])

    def _plan(self, foot: str, xi: np.ndarray, swing: _Swing | None = None) -> StepPlan:
        plant = self.plant
        side = 1 if foot == "left" else -1
        stance = plant.sole_corners(_other(foot))
        corners = plant.sole_corners(foot)
        if swing is None:
            return plan_step(xi, stance, corners, side, self.omega, self.limits)
        elapsed = plant.time - swing.start_time
        return plan_step(
            xi,
            stance,
            corners,
            side,
            self.omega,
            self.limits,
            elapsed=elapsed,
            duration=swing.duration,
            offset=swing.offset,
            cross=swing.cross,
        )

    def _start(self, foot: str, xi: np.ndarray, plan: StepPlan) -> None:
        """Lift ``foot`` (single support on the other) for the step ``plan``."""
        plant = self.plant
        stance = _other(foot)
        plant.set_support(stance)
        floor = plant.state(f"{stance}_foot_z").y
        sole = plant.sole_corners(foot).mean(axis=0)
        self._swing = _Swing(
            foot=foot,
            start_time=plant.time,
            duration=plan.duration,
            start=sole,
            height=max(plant.state(f"{foot}_foot_z").y - floor, 0.0),
            floor=floor,
            decided=xi,
            target=plan.landing,
            predicted=plan.capture_point,
            offset=plan.offset,
            cross=plan.cross,
        )
        if plan.cross:
            stance_corners = plant.sole_corners(stance)
            gap = cross_gap(stance_corners, plant.sole_corners(foot), self.limits.clearance)
            self._swing.y_start = cross_y_start(
                float(sole[0]),
                float(plan.landing[0]),
                float(stance_corners[:, 0].mean()),
                plan.cross,
                gap,
            )
        for axis in "xyz":
            plant.set_gains(f"{foot}_foot_{axis}", self.foot_gains.kp, self.foot_gains.kd)
        self._drive(self._swing)

    def _drive(self, swing: _Swing) -> None:
        plant = self.plant
        foot = swing.foot
        if swing.landing and plant.support == "double":
            self._landed(swing)
            return
        elapsed = plant.time - swing.start_time
        s = elapsed / swing.duration
        share, rates = swing_profile(s, swing.cross, swing.y_start)
        if s < REPLAN:
            plan = self._plan(foot, capture_point(plant, self.omega), swing)
            swing.target, swing.predicted = plan.landing, plan.capture_point
        move = swing.target - swing.start
        for i, axis in enumerate("xy"):
            y_set = float(swing.start[i] + move[i] * share[i])
            yd_set = float(move[i] * rates[i] / swing.duration)
            plant.set_setpoints(f"{foot}_foot_{axis}", y_set, yd_set)
        apex = max(self.limits.lift, swing.height)
        if s < APEX_AT:
            z0, z1, part, span = swing.height, apex, s / APEX_AT, APEX_AT
        else:
            z0, z1 = apex, -self.landing_depth - SINK
            part, span = (s - APEX_AT) / (1.0 - APEX_AT), 1.0 - APEX_AT
        pos, rate = min_jerk(part)
        z_rate = (z1 - z0) * rate / (span * swing.duration)
        plant.set_setpoints(f"{foot}_foot_z", swing.floor + z0 + (z1 - z0) * pos, z_rate)
        if s >= LAND_AT and not swing.landing:
            swing.landing = True  # the plant's landing takes over at the first contact
            plant.set_support("double")

    def _landed(self, swing: _Swing) -> None:
        plant = self.plant
        sole = plant.sole_corners(swing.foot).mean(axis=0)
        self.steps.append(
            CaptureStepReport(
                foot=swing.foot,
                lift_off=swing.start_time,
                touchdown=plant.time,
                duration=swing.duration,
                capture_point=_pair(swing.decided),
                predicted=_pair(swing.predicted),
                target=_pair(swing.target),
                landed=_pair(sole),
                cross=swing.cross,
            )
        )
        self._swing = None

    def report(self) -> tuple[CaptureStepReport, ...]:
        """The steps taken, and a swing under way (not landed) last."""
        swing = self._swing
        if swing is None:
            return tuple(self.steps)
        open_step = CaptureStepReport(
            foot=swing.foot,
            lift_off=swing.start_time,
            touchdown=None,
            duration=swing.duration,
            capture_point=_pair(swing.decided),
            predicted=_pair(swing.predicted),
            target=_pair(swing.target),
            landed=None,
            cross=swing.cross,
        )
        return (*self.steps, open_step)


def _pair(v: np.ndarray) -> tuple[float, float]:
    return float(v[0]), float(v[1])

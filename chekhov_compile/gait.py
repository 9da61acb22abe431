"""Gait generator: a walking plan (QSP) for the biped after Fig. 5 of the paper.

The walk is a sequence of qualitative states: an initial double support that shifts the
centre of mass (CM) from rest, then per step ``k`` a single support (the swing foot in
the air, from ``lift_off_k`` to ``touchdown_k``) and a double support (both feet down,
from ``touchdown_k`` to ``lift_off_{k+1}``, or to ``stop`` after the last step, where the
CM comes to rest between the feet). The right foot swings first, as in the paper.

Systems (the plant's channel names):

- ``cm_y`` (lateral) and ``cm_x`` (forward): the linear inverted pendulum (LIPM) in the
  plan's SISO form, ``kp = −ω²`` with ``ω² = g/z``, ``kd = 0``, ``yd_set = 0``, so that
  ``y_set`` *is* the zero-moment point (ZMP) and its limits are the base of support: the
  stance foot's ZMP box in single support, the span of both feet in double support.
- ``left_foot_x``/``right_foot_x`` and ``left_foot_z``/``right_foot_z``: the swing
  foot's sole centre, a stable PD: forward from its old footprint to the new one, and up
  to the swing height (``lift_k``, until ``apex_k``) then down to the ground (``lower_k``).

The goal regions follow the LIPM's own coordinates. With the ZMP ``p`` held, the
capture point ``ξ = y + y'/ω`` diverges from it, ``ξ' = ω (ξ − p)``, while ``η = y − y'/ω``
converges to it. A nominal walk is planned on ξ (backwards from the final rest point, the
usual divergent-component recursion, with the ZMP at the stance foot in single support
and between the feet in double support) and η is integrated forwards from rest. The
handover region at each lift-off, explicit ``init`` of the single support and goal of the
double support before it, is the parallelogram ``|y − y_nom| ≤ cm_position_tolerance``,
``|ξ − ξ_nom| ≤ capture_point_tolerance`` around that nominal: position and velocity are
coordinated the way an unstable pendulum needs. The goal of each single support is
looser and physical: the CM between the feet with its capture point inside the
double-support base, i.e. capturable; the single support and the double support after
it form one chain, so the compiler refines that goal by the fan-out over the double
support's durations. Explicit init regions at every lift-off cut the chains there, which
keeps the fan-out to one step.

With foothold regions (:class:`FootholdRegions`, ``--foothold-region DX,DY``) every
landing may be offset within a box of its nominal point, relative to the landing before
it: the plan then gives each system its axis, each activity its frame (the last landing
it depends on), a lateral swing per step, swing starts widened by the previous region and
double-support ZMP spans that hold for every landing; the compiler widens the goals that
end at a landing (docs/walking.md, "Foothold regions").

The plan is built as a :class:`~chekhov_compile.plan.Plan` model, part by part
(:class:`Walk`: events, systems, the activities of each phase, the constraints), and
written once by :func:`chekhov_compile.plan.writing.plan_yaml`. Its numbers are rounded to
5 decimals (:func:`rounded`), so the file reads back to the same model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from pydantic import TypeAdapter, ValidationError

from chekhov_compile.plan import (
    Activity,
    BoxRegion,
    Constraint,
    Foothold,
    FootholdRegion,
    Name,
    PolygonRegion,
    SetpointLimits,
    System,
)
from chekhov_compile.plan.writing import CommentedPlan, Noted, commented_plan

if TYPE_CHECKING:
    from chekhov_run.plants.biped.robot import Robot

__all__ = [
    "FINAL_STEPS",
    "FootholdRegions",
    "GaitParameters",
    "Walk",
    "gait_command",
    "gait_plan",
    "generate_gait",
    "robot_gait_defaults",
]

GRAVITY = 9.81  # [m/s²]
#: The home biped's leg (hip anchor above the sole, straight) [m], to which the defaults'
#: step length, swing height and swing reach were tuned (docs/walking.md#parameters).
HOME_LEG_LENGTH = 0.86
#: The home biped's leg reach: the farthest one sole lands ahead of the other with both
#: legs straight at the stance hip height, ``Robot.max_step_length`` of its description [m].
HOME_MAX_STEP = 0.569
#: The least gap [m] between the two soles' inner edges a lateral landing offset may leave
#: (self-collision: the swing foot passes the stance foot).
MIN_SOLE_GAP = 0.02
#: How the walk's last step lands (``qsp-compile gait --final-step``): ``ahead``, a step
#: ahead of the stance foot like every other (the walk stops with the feet a step apart),
#: or ``together``, alongside it (same x, ``step_width`` apart: the feet side by side).
FINAL_STEPS = ("ahead", "together")


@dataclass(frozen=True)
class FootholdRegions:
    """Foothold regions of a walk (``qsp-compile gait --foothold-region DX,DY``).

    Every landing may be offset by x ∈ [−dx, dx], y ∈ [−dy, dy] [m] from its nominal
    point, relative to where the landing before it was, clipped by the leg's reach and by
    self-collision (:meth:`Walk.region`).

    With ``away`` (``--foothold-sides away``) only the halves away from the back foot are
    kept, x ∈ [0, dx] and y outwards in [0, dy]: the back foot then never comes nearer in
    the landing's frame, so the double supports' ZMP spans need no shrinking
    (:meth:`Walk.double_support_zmp`) and the walk is nowhere tighter than with fixed
    footholds; a push towards the stance foot or backwards gets no step (inwards, the
    soles' gap leaves little room anyway).

    Attributes:
        dx: forward half-width [m], ≥ 0.
        dy: lateral half-width [m], ≥ 0.
        max_step: the leg's reach, the farthest one sole may land ahead of the other [m]
            (``Robot.max_step_length``); default the home biped's.
        away: keep only the offsets that move the landing away from the back foot.
    """

    dx: float
    dy: float
    max_step: float = HOME_MAX_STEP
    away: bool = False

    def __post_init__(self) -> None:
        """Validate the half-widths.

        Raises:
            ValueError: a half-width is negative or not finite, or both are 0.
        """
        for name in ("dx", "dy"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"foothold region {name} must be a finite number ≥ 0 [m]")
        if self.dx == 0 and self.dy == 0:
            raise ValueError("foothold region 0,0 is the fixed footholds: leave the option out")

    @classmethod
    def parse(
        cls, text: str, max_step: float = HOME_MAX_STEP, away: bool = False
    ) -> FootholdRegions:
        """Read ``DX,DY`` [m] (``--foothold-region 0.08,0.05``).

        Raises:
            ValueError: not two numbers separated by a comma, or out of range.
        """
        parts = text.split(",")
        try:
            dx, dy = (float(part) for part in parts)
        except ValueError:
            raise ValueError(
                f"--foothold-region takes DX,DY in metres (e.g. 0.08,0.05), not {text!r}"
            ) from None
        return cls(dx, dy, max_step, away)

    @property
    def text(self) -> str:
        """The option's value, ``DX,DY``, as the header's command writes it."""
        return f"{self.dx:g},{self.dy:g}"


@dataclass(frozen=True)
class GaitParameters:
    """Parameters of a straight walk; the defaults fit our biped (0.8 m legs).

    Every field is a CLI option of ``qsp-compile gait`` (underscores become dashes). Why
    the defaults are what they are, with the measurements behind them:
    docs/walking.md#parameters.

    Attributes:
        steps: number of steps (each lands one foot), at least 1; default 4.
        step_length: forward distance between successive footprints [m]; default 0.2.
        step_width: lateral distance between the two feet's sole centres [m]; default 0.2.
        cm_height: height z of the CM above the ground [m], ω² = g / z; default 0.735.
        foot_length: length of the sole's contact rectangle [m]; default 0.2.
        foot_width: width of the sole's contact rectangle [m]; default 0.08.
        zmp_margin: distance kept between the ZMP and the feet's edges [m] in double
            support; default 0.015 (the least corner force on the other foot costs CoP
            range).
        single_support_zmp_margin: the same on the one stance sole in single support [m];
            default 0.01 (the rest of the margin covers a trunk CM the robot cannot see).
        stance_reach_behind: how far behind a sole's centre the ZMP may be asked [m], when
            that is less than the sole (less its margin) reaches: the stance leg's torque
            limits (``Robot.sole_reach``), in single and double support (the back foot's)
            and the initial weight shift; default 0: the sole alone bounds it.
        stance_reach_ahead: the same ahead of a sole's centre [m] (the front foot's in
            double support); default 0: the sole alone.
        single_support_min: shortest single support (swing) [s]; default 0.45.
        single_support_max: longest single support (swing) [s]; default 0.8.
        double_support_min: shortest double support between two steps [s]; default 0.1.
        double_support_max: longest double support between two steps [s]; default 0.3.
        step_duration_min: shortest time between the same event of successive steps [s];
            default 0.7.
        step_duration_max: longest time between the same event of successive steps [s];
            default 1.1.
        initial_double_support_min: shortest weight shift before the first lift-off [s];
            default 0.4.
        initial_double_support_max: longest weight shift before the first lift-off [s];
            default 1.0.
        final_double_support_min: shortest time from the last touchdown to rest [s];
            default 0.5.
        final_double_support_max: longest time from the last touchdown to rest [s];
            default 1.5.
        swing_height: height the swing foot is lifted to [m]; default 0.05.
        swing_phase_min: shortest lift and shortest descent of the swing foot [s];
            default 0.2.
        foot_kp: position gain of the swing-foot height channels [1/s²]; default 400.
        foot_kd: velocity gain of the swing-foot height channels [1/s]; default 40.
        foot_x_kp: position gain of the swing-foot forward channels [1/s²]; default 100
            (softer than the lift: a PD step demands kp·Δx at once, and the swing leg's
            reaction moves the CM).
        foot_x_kd: velocity gain of the swing-foot forward channels [1/s]; default 20.
        foot_x_reach: how far past the new footprint the swing's setpoint may aim [m], in
            [0, step_length]; default 0.06 (on the biped the sole lags its law just after
            lift-off, and the dispatcher makes that up by aiming further).
        control_period: dispatcher tick [s]; default 0.01.
        cm_position_tolerance: half-width in CM position of the lift-off regions [m];
            default 0.03 (wide, so that pushes and model errors stay inside).
        capture_point_tolerance: half-width in capture point of the lift-off regions [m],
            at most foot_width / 2 − single_support_zmp_margin; default 0.02 (keeps part
            of a foot's ZMP range in reserve for a lift-off at the region's edge).
        rest_position_tolerance: half-width in CM position of the start and stop [m];
            default 0.01.
        rest_velocity_tolerance: half-width in CM velocity of the start and stop [m/s];
            default 0.02.
        foot_position_tolerance: half-width in position of the swing-foot goals [m];
            default 0.01.
        foot_velocity_tolerance: half-width in velocity of the swing-foot goals [m/s];
            default 0.1.
        landing_velocity: the descent's goal is centred on this sinking speed [m/s], in
            [0, foot_velocity_tolerance); default 0.075.
    """

    steps: int = 4
    step_length: float = 0.2  # [m]
    step_width: float = 0.2  # [m]
    cm_height: float = 0.735  # [m]
    foot_length: float = 0.2  # [m]
    foot_width: float = 0.08  # [m]
    zmp_margin: float = 0.015  # [m]
    single_support_zmp_margin: float = 0.01  # [m]
    stance_reach_behind: float = 0.0  # [m], 0: the sole's
    stance_reach_ahead: float = 0.0  # [m], 0: the sole's
    single_support_min: float = 0.45  # [s]
    single_support_max: float = 0.8  # [s]
    double_support_min: float = 0.1  # [s]
    double_support_max: float = 0.3  # [s]
    step_duration_min: float = 0.7  # [s]
    step_duration_max: float = 1.1  # [s]
    initial_double_support_min: float = 0.4  # [s]
    initial_double_support_max: float = 1.0  # [s]
    final_double_support_min: float = 0.5  # [s]
    final_double_support_max: float = 1.5  # [s]
    swing_height: float = 0.05  # [m]
    swing_phase_min: float = 0.2  # [s]
    foot_kp: float = 400.0  # [1/s²]
    foot_kd: float = 40.0  # [1/s]
    foot_x_kp: float = 100.0  # [1/s²]
    foot_x_kd: float = 20.0  # [1/s]
    foot_x_reach: float = 0.06  # [m]
    control_period: float = 0.01  # [s]
    cm_position_tolerance: float = 0.03  # [m]
    capture_point_tolerance: float = 0.02  # [m]
    rest_position_tolerance: float = 0.01  # [m]
    rest_velocity_tolerance: float = 0.02  # [m/s]
    foot_position_tolerance: float = 0.01  # [m]
    foot_velocity_tolerance: float = 0.1  # [m/s]
    landing_velocity: float = 0.075  # [m/s]

    def __post_init__(self) -> None:
        """Validate the parameters.

        Raises:
            ValueError: a parameter is out of range; the message names it and its range.
        """
        _validate(self)

    @property
    def omega(self) -> float:
        """Natural frequency of the pendulum ω = sqrt(g / cm_height) [1/s]."""
        return math.sqrt(GRAVITY / self.cm_height)

    def zmp_reach_x(self, margin: float) -> tuple[float, float]:
        """Return how far (behind, ahead) of a sole's centre the ZMP may be asked [m].

        ``foot_length / 2 − margin`` each way, within :attr:`stance_reach_behind` and
        :attr:`stance_reach_ahead` where they are set (> 0).
        """
        half = self.foot_length / 2 - margin
        behind, ahead = self.stance_reach_behind, self.stance_reach_ahead
        return (min(half, behind) if behind > 0 else half, min(half, ahead) if ahead > 0 else half)


def _validate(p: GaitParameters) -> None:
    """Raise ``ValueError`` for the first parameter that makes no sense."""
    if isinstance(p.steps, bool) or not isinstance(p.steps, int):
        raise ValueError(f"steps must be a whole number, got {p.steps!r}")
    if p.steps < 1:
        raise ValueError(f"steps must be at least 1, got {p.steps}")
    for f in fields(p):
        value = getattr(p, f.name)
        if f.name != "steps" and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise ValueError(f"{f.name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{f.name} must be finite, got {value}")
    positive = [
        f.name
        for f in fields(p)
        if f.name
        not in (
            "steps",
            "zmp_margin",
            "single_support_zmp_margin",
            "stance_reach_behind",
            "stance_reach_ahead",
            "landing_velocity",
            "foot_x_reach",
        )
    ]
    for name in positive:
        if getattr(p, name) <= 0:
            raise ValueError(f"{name} must be positive, got {getattr(p, name)}")
    for name in (
        "zmp_margin",
        "single_support_zmp_margin",
        "stance_reach_behind",
        "stance_reach_ahead",
    ):
        if getattr(p, name) < 0:
            raise ValueError(f"{name} must be zero or positive, got {getattr(p, name)}")
    if not 0 <= p.foot_x_reach <= p.step_length:
        raise ValueError(
            f"foot_x_reach must be in [0, step_length {p.step_length}] m, got {p.foot_x_reach}"
        )
    if not 0 <= p.landing_velocity < p.foot_velocity_tolerance:
        # A landed foot is still: its velocity 0 must stay inside the descent's goal.
        raise ValueError(
            f"landing_velocity must be in [0, foot_velocity_tolerance "
            f"{p.foot_velocity_tolerance}) m/s, got {p.landing_velocity}"
        )
    for name in ("zmp_margin", "single_support_zmp_margin"):
        if 2 * getattr(p, name) >= min(p.foot_length, p.foot_width):
            raise ValueError(
                f"{name} {getattr(p, name)} m leaves no ZMP box on a {p.foot_length} x "
                f"{p.foot_width} m sole; it must be less than half the sole's width"
            )
    if p.step_width <= p.foot_width:
        raise ValueError(
            f"step_width {p.step_width} m must exceed foot_width {p.foot_width} m (the feet "
            "would overlap)"
        )
    for phase in (
        "single_support",
        "double_support",
        "step_duration",
        "initial_double_support",
        "final_double_support",
    ):
        _check_bounds(p, phase)
    shortest_step = p.single_support_min + p.double_support_min
    longest_step = p.single_support_max + p.double_support_max
    if p.step_duration_min > longest_step or p.step_duration_max < shortest_step:
        raise ValueError(
            f"step_duration [{p.step_duration_min}, {p.step_duration_max}] s does not meet "
            f"single + double support [{shortest_step:g}, {longest_step:g}] s"
        )
    if 2 * p.swing_phase_min > p.single_support_min:
        raise ValueError(
            f"swing_phase_min {p.swing_phase_min} s: a lift and a descent take at least "
            f"{2 * p.swing_phase_min:g} s, longer than single_support_min "
            f"{p.single_support_min} s"
        )
    if p.capture_point_tolerance > p.foot_width / 2 - p.single_support_zmp_margin:
        # A wider capture-point spread than the ZMP can move laterally is not
        # controllable in single support (the pendulum only amplifies it).
        raise ValueError(
            f"capture_point_tolerance {p.capture_point_tolerance} m exceeds the lateral "
            f"ZMP range {p.foot_width / 2 - p.single_support_zmp_margin:g} m of one foot "
            f"(foot_width / 2 - single_support_zmp_margin); lower capture_point_tolerance "
            "to at most that"
        )
    shortest = min(
        p.single_support_min,
        p.double_support_min,
        p.initial_double_support_min,
        p.final_double_support_min,
        p.swing_phase_min,
    )
    if p.control_period > shortest:
        raise ValueError(
            f"control_period {p.control_period} s is longer than the shortest phase {shortest:g} s"
        )


def robot_gait_defaults(robot: Robot) -> dict[str, Any]:
    """Return the gait parameters sized to a described robot (``qsp-compile gait --robot``).

    Rounded to the millimetre:

    - ``foot_length``, ``foot_width``: the left sole's extent (``Robot.sole_size``);
    - ``step_width``: the hip width (the feet under the hips);
    - ``step_length``, ``foot_x_reach``: the defaults (0.2, 0.06 m, tuned on the home
      biped) scaled by the leg length ℓ / 0.86 m;
    - ``cm_height``: ``Robot.walking_cm_height(step_length)``, the stance CM height, or
      lower where the stance leaves the legs too straight for the step (the Booster T1);
    - ``stance_reach_behind``, ``stance_reach_ahead``: the soles' CoP reach under the
      legs' torque limits (``Robot.sole_reach``, the lesser foot's), rounded down, each
      only where it is shorter than the sole's own single-support reach (the T1's ankle
      pitch: 7.1 cm behind, 5.1 cm ahead of a sole 11.15 cm long each way). Without it
      the plan asks the T1 to brake with a CoP its ankles cannot hold, the QP delivers
      less, and the forward CM runs ahead of the plan (docs/robustness.md, "The T1's ankles").

    For the home biped these are the defaults. Every other parameter keeps its default
    (the timing, the margins [m], the tolerances: not scaled, see docs/robots.md). The
    swing height too: scaled (3.2 cm on the T1), the dispatcher's target for the apex
    lands at the end of its window and the walk aborts in its first swing (measured:
    docs/robots.md); the T1 walks with the default 5 cm.

    Raises:
        ValueError: the robot's legs cannot reach its scaled step at any height.
    """
    default = GaitParameters()
    scale = robot.leg_length / HOME_LEG_LENGTH
    length, width = robot.sole_size("left")
    step = round(default.step_length * scale, 3)
    sizes: dict[str, Any] = {
        "foot_length": round(length, 3),
        "foot_width": round(width, 3),
        "step_width": round(robot.hip_width, 3),
        "step_length": step,
        "foot_x_reach": round(default.foot_x_reach * scale, 3),
        "cm_height": round(robot.walking_cm_height(step), 3),
    }
    sole = round(length, 3) / 2 - default.single_support_zmp_margin  # [m] the sole's own
    for i, side in enumerate(("behind", "ahead")):
        reach = math.floor(1000.0 * min(r[i] for r in robot.sole_reach.values())) / 1000.0
        if reach < sole:
            sizes[f"stance_reach_{side}"] = max(reach, 0.001)
    return sizes


def _check_bounds(p: GaitParameters, phase: str) -> None:
    lo, hi = getattr(p, f"{phase}_min"), getattr(p, f"{phase}_max")
    if lo > hi:
        raise ValueError(f"{phase}_min {lo} s is greater than {phase}_max {hi} s")


# ---------------------------------------------------------------------------------------
# The nominal walk


@dataclass(frozen=True)
class _Phase:
    """One qualitative state of the nominal walk, on one axis."""

    zmp: float  # [m] nominal ZMP, held over the phase
    duration: float  # [s] nominal duration
    zmp_box: tuple[float, float]  # [m] setpoint limits (base of support on this axis)


@dataclass(frozen=True)
class Footprints:
    """Where the feet are: sole centres per step, and which foot swings."""

    x: list[float]  # x[k]: forward position [m] of the foot that lands at step k (x[0] = 0)
    y_left: float  # [m]
    y_right: float  # [m]

    @staticmethod
    def swing(k: int) -> str:
        """Return which foot swings at step ``k`` (1-based): the right one first."""
        return "right" if k % 2 == 1 else "left"

    def lateral(self, foot: str) -> float:
        """Return the lateral position [m] of ``foot``."""
        return self.y_left if foot == "left" else self.y_right

    def previous_x(self, k: int) -> float:
        """Return where the foot swinging at step ``k`` stood before [m]."""
        return self.x[k - 2] if k >= 2 else 0.0


def _footprints(p: GaitParameters, together: bool = False) -> Footprints:
    """Return the footprints: landing k at ``k · step_length``.

    With ``together`` the last landing is alongside the one before it (``x[N] = x[N − 1]``).
    """
    x = [k * p.step_length for k in range(p.steps + 1)]
    if together:
        x[-1] = x[-2]
    return Footprints(
        x=x,
        y_left=p.step_width / 2,
        y_right=-p.step_width / 2,
    )


def _phases(p: GaitParameters, axis: str, together: bool = False) -> list[_Phase]:
    """Return the single- and double-support phases after the initial one, on ``axis``.

    Order: SS_1, DS_1, SS_2, DS_2, …, SS_N, DS_N (the final double support). With
    ``together`` (the last landing alongside, :func:`_footprints`) the final double
    support's forward span is the soles' own, ``x[N−1] − reach_behind`` to
    ``x[N−1] + reach_ahead``: with the lateral span, a box the two soles' hull contains.
    """
    feet = _footprints(p, together)
    back_x, ahead_x = p.zmp_reach_x(p.zmp_margin)  # [m] ZMP reach from a sole's centre in DS
    half_y = p.foot_width / 2 - p.zmp_margin  # [m]
    ss_back_x, ss_ahead_x = p.zmp_reach_x(p.single_support_zmp_margin)  # [m] the same in SS
    ss_y = p.foot_width / 2 - p.single_support_zmp_margin  # [m]
    t_ss = (p.single_support_min + p.single_support_max) / 2
    t_ds = (p.double_support_min + p.double_support_max) / 2
    t_final = (p.final_double_support_min + p.final_double_support_max) / 2
    out: list[_Phase] = []
    for k in range(1, p.steps + 1):
        stance = "left" if feet.swing(k) == "right" else "right"
        if axis == "x":
            s = feet.x[k - 1]  # the stance foot landed at step k - 1 (or stood at 0)
            out.append(_Phase(s, t_ss, (s - ss_back_x, s + ss_ahead_x)))
            lo, hi = feet.x[k - 1], feet.x[k]
            out.append(
                _Phase(
                    (lo + hi) / 2, t_final if k == p.steps else t_ds, (lo - back_x, hi + ahead_x)
                )
            )
        else:
            s = feet.lateral(stance)
            out.append(_Phase(s, t_ss, (s - ss_y, s + ss_y)))
            out.append(
                _Phase(
                    0.0,
                    t_final if k == p.steps else t_ds,
                    (feet.y_right - half_y, feet.y_left + half_y),
                )
            )
    return out


@dataclass(frozen=True)
class _Nominal:
    """The nominal CM state at every phase boundary, in LIPM coordinates, on one axis."""

    xi: list[float]  # [m] capture point at the start of each phase (after the initial one)
    eta: list[float]  # [m] convergent component at the same instants
    initial_zmp: float  # [m] ZMP of the initial double support


def _nominal(p: GaitParameters, axis: str, phases: Sequence[_Phase]) -> _Nominal:
    """Plan the capture point backwards from rest and the CM forwards from rest.

    Raises:
        ValueError: the initial double support cannot launch the nominal walk with a ZMP
            inside the feet.
    """
    w = p.omega
    # The walk ends at rest over the final ZMP: the capture point sits on it.
    xi_end = phases[-1].zmp
    xi = [0.0] * len(phases)
    xi[-1] = xi_end  # ξ' = 0 in the final double support
    for i in range(len(phases) - 2, -1, -1):
        ph = phases[i]
        xi[i] = ph.zmp + (xi[i + 1] - ph.zmp) * math.exp(-w * ph.duration)
    # Initial double support from rest at the origin (ξ = η = 0): one held ZMP p0 takes
    # ξ to xi[0] in the nominal time, ξ(T) = p0 (1 − e^{ωT}).
    t0 = (p.initial_double_support_min + p.initial_double_support_max) / 2
    p0 = xi[0] / (1.0 - math.exp(w * t0))
    if axis == "x":
        behind, ahead = p.zmp_reach_x(p.zmp_margin)
        lo, hi = -behind, ahead
    else:
        half = p.foot_width / 2 - p.zmp_margin
        lo, hi = -p.step_width / 2 - half, p.step_width / 2 + half
    if not lo <= p0 <= hi:
        raise ValueError(
            f"the initial double support cannot start this walk: its nominal "
            f"{t0:g} s needs a ZMP at {p0:.3f} m on axis {axis}, outside the feet "
            f"[{lo:g}, {hi:g}] m; raise initial_double_support_min/max"
        )
    eta = [0.0] * len(phases)
    eta[0] = p0 + (0.0 - p0) * math.exp(-w * t0)
    for i in range(1, len(phases)):
        ph = phases[i - 1]
        eta[i] = ph.zmp + (eta[i - 1] - ph.zmp) * math.exp(-w * ph.duration)
    return _Nominal(xi=xi, eta=eta, initial_zmp=p0)


# ---------------------------------------------------------------------------------------
# Plan parts: numbers, regions and constraints as models


def rounded(x: float) -> float:
    """Return ``x`` rounded to 5 decimals (10 µm, 10 µs), never ``-0.0``: a plan's number."""
    r = round(float(x), 5)
    return r if r != 0 else 0.0


def number_text(x: float) -> str:
    """Return ``x`` rounded as in the plan, as comments and descriptions write it."""
    return repr(rounded(x))


def box(y: tuple[float, float], ydot: tuple[float, float]) -> BoxRegion:
    """Return the box ``y`` [m] × ``ydot`` [m/s] of the phase plane, its bounds rounded."""
    return BoxRegion(y=(rounded(y[0]), rounded(y[1])), ydot=(rounded(ydot[0]), rounded(ydot[1])))


def setpoints(y: tuple[float, float], ydot: tuple[float, float] = (0.0, 0.0)) -> SetpointLimits:
    """Return setpoint limits ``y_set`` in ``y`` [m], ``yd_set`` in ``ydot`` [m/s] (default 0)."""
    return SetpointLimits(
        y=(rounded(y[0]), rounded(y[1])), ydot=(rounded(ydot[0]), rounded(ydot[1]))
    )


def _polygon(corners: Sequence[tuple[float, float]]) -> PolygonRegion:
    """Return the polygon of ``corners`` ``(y, y')``, rounded, in the order given."""
    return PolygonRegion(vertices=[(rounded(y), rounded(v)) for y, v in corners])


def _capture_region(y: float, xi: float, dy: float, dxi: float, omega: float) -> PolygonRegion:
    """Return the states (u, u') with |u − y| ≤ dy, |u + u'/ω − ξ| ≤ dxi.

    A parallelogram: in the phase plane u' = ω (capture point − u), so the sides of
    constant capture point have slope −ω. Corners counter-clockwise from the lowest u.
    """
    corners = []
    for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        u = y + s * dy
        corners.append((u, omega * (xi + t * dxi - u)))
    return _polygon(corners)


def _capturable_region(
    y_range: tuple[float, float], xi_range: tuple[float, float], omega: float
) -> PolygonRegion:
    """Return {y in y_range, ξ in xi_range} (a parallelogram), corners counter-clockwise."""
    (y0, y1), (x0, x1) = y_range, xi_range
    corners = [(y0, x0), (y1, x0), (y1, x1), (y0, x1)]
    return _polygon([(y, omega * (x - y)) for y, x in corners])


def between(
    earlier: str, later: str, lo: float, hi: float, note: str | None = None
) -> Noted[Constraint]:
    """Return ``lo ≤ t(later) − t(earlier) ≤ hi`` [s] (bounds rounded), with a comment."""
    bounds = {"from": earlier, "to": later, "min": rounded(lo), "max": rounded(hi)}
    return Noted(Constraint.model_validate(bounds), note)


def validate_plan_name(name: str) -> None:
    """Raise ``ValueError`` when ``name`` is not a valid plan name (see ``Name``)."""
    try:
        TypeAdapter(Name).validate_python(name)
    except ValidationError:
        raise ValueError(
            f"invalid plan name {name!r}: use letters, digits, '_', '-' or '.', starting "
            "with a letter or '_', at most 64 characters"
        ) from None


def lift_off(k: int) -> str:
    """Return the name of step ``k``'s lift-off event."""
    return f"lift_off_{k}"


def touchdown(k: int) -> str:
    """Return the name of step ``k``'s touchdown event."""
    return f"touchdown_{k}"


def foothold_name(k: int) -> str:
    """Return the name of landing ``k``'s foothold (its frame)."""
    return f"foothold_{k}"


# ---------------------------------------------------------------------------------------
# The walk's plan, part by part


@dataclass(frozen=True)
class Walk:
    """The nominal walk of a parameter set, and the parts of its plan.

    Build it with :meth:`of`. :func:`gait_plan` assembles its parts into the walking
    plan; :mod:`chekhov_compile.kick` assembles most of them into a walk and a kick.

    Attributes:
        params: the gait parameters.
        feet: the footprints.
        phases: per axis (``"x"``, ``"y"``), the single and double supports after the
            initial one.
        nominal: per axis, the nominal CM state at every phase boundary.
    """

    params: GaitParameters
    feet: Footprints
    phases: Mapping[str, list[_Phase]]
    nominal: Mapping[str, _Nominal]
    regions: FootholdRegions | None = None
    final_step: str = "ahead"

    @classmethod
    def of(
        cls,
        params: GaitParameters,
        regions: FootholdRegions | None = None,
        final_step: str = "ahead",
    ) -> Walk:
        """Plan the nominal walk of ``params``, with foothold ``regions`` (None: fixed).

        ``final_step`` (one of :data:`FINAL_STEPS`): ``together`` lands the last step
        alongside the stance foot, so the walk stops with the feet side by side.

        Raises:
            ValueError: the initial double support is too short to launch the walk, or
                ``final_step`` is not one of :data:`FINAL_STEPS`.
        """
        if final_step not in FINAL_STEPS:
            raise ValueError(
                f"final step {final_step!r}: it must be one of {', '.join(FINAL_STEPS)}"
            )
        together = final_step == "together"
        phases = {axis: _phases(params, axis, together) for axis in ("x", "y")}
        nominal = {axis: _nominal(params, axis, phases[axis]) for axis in ("x", "y")}
        return cls(params, _footprints(params, together), phases, nominal, regions, final_step)

    @property
    def together(self) -> bool:
        """Whether the last step lands alongside the stance foot (``--final-step together``)."""
        return self.final_step == "together"

    # Foothold regions

    def region(self, k: int) -> tuple[FootholdRegion, list[str]]:
        """Return landing ``k``'s offsets [m] after clipping, and what clipped them.

        Forward: the new footprint never behind the stance foot (``x ≥ −step_length``)
        and within the leg's reach of it (``step_length + x ≤ max_step``); lateral: the
        soles' inner edges at least :data:`MIN_SOLE_GAP` apart (the lateral spacing never
        below ``foot_width + MIN_SOLE_GAP``).
        """
        assert self.regions is not None
        p = self.params
        if self.together and k == p.steps:
            # Alongside the stance foot: an offset would undo the side-by-side stop.
            fixed = FootholdRegion(x=(0.0, 0.0), y=(0.0, 0.0))
            return fixed, ["the last landing alongside the stance foot (--final-step together)"]
        dx, dy = self.regions.dx, self.regions.dy
        clips: list[str] = []
        x_lo, x_hi = (0.0 if self.regions.away else -dx), dx
        if x_lo < -p.step_length:
            x_lo = -p.step_length
            clips.append(f"x ≥ {number_text(x_lo)} (not behind the stance foot)")
        longest = self.regions.max_step - p.step_length
        if x_hi > longest:
            x_hi = max(longest, 0.0)
            clips.append(f"x ≤ {number_text(x_hi)} (leg reach)")
        inward = p.step_width - p.foot_width - MIN_SOLE_GAP  # [m] room towards the stance foot
        y_lo, y_hi = -dy, dy
        if self.regions.away:  # outwards only: away from the stance (back) foot
            if self.feet.swing(k) == "right":  # inwards is +y
                y_hi = 0.0
            else:
                y_lo = 0.0
        elif dy > inward:
            if self.feet.swing(k) == "right":  # inwards is +y
                y_hi = inward
            else:
                y_lo = -inward
            clips.append(f"|y| ≤ {number_text(inward)} inwards (self-collision)")
        region = FootholdRegion(x=(rounded(x_lo), rounded(x_hi)), y=(rounded(y_lo), rounded(y_hi)))
        return region, clips

    def offsets(self, k: int, axis: str) -> tuple[float, float]:
        """Return landing ``k``'s offsets [m] along ``axis``; (0, 0) without regions or k < 1."""
        if self.regions is None or k < 1:
            return (0.0, 0.0)
        return self.region(k)[0].along(axis)

    def _in_frame(self, k: int, activity: Activity) -> Activity:
        """Return ``activity`` in landing ``k``'s frame (unchanged without regions or k < 1)."""
        if self.regions is None or k < 1:
            return activity
        return activity.model_copy(update={"foothold": foothold_name(k)})

    def footholds(self) -> list[Noted[Foothold]]:
        """Return the footholds, one per landing ([] without regions)."""
        if self.regions is None:
            return []
        out = []
        for k in range(1, self.params.steps + 1):
            region, clips = self.region(k)
            foothold = Foothold(
                name=foothold_name(k),
                landing=touchdown(k),
                swing=[f"swing_{k}_x", f"swing_{k}_y"],
                region=region,
            )
            out.append(Noted(foothold, "clipped: " + "; ".join(clips) if clips else None))
        return out

    def double_support_zmp(self, axis: str, k: int) -> tuple[float, float]:
        """Return the ZMP span [m] of the double support after landing ``k`` on ``axis``.

        With foothold regions the back foot (landed before) is in the frame before, so in
        landing ``k``'s frame it sits at its nominal point minus landing ``k``'s offset: the
        span is the nominal one shrunk on the back foot's side by the offset that moves it
        inwards (``max(0, −lo)`` on the low side, ``max(0, hi)`` on the high side), so that
        it holds for every landing in the region.
        """
        lo, hi = self.phases[axis][2 * (k - 1) + 1].zmp_box
        o_lo, o_hi = self.offsets(k, axis)
        back_is_low = axis == "x" or self.feet.swing(k) == "left"
        if back_is_low:
            return (lo + max(0.0, -o_lo), hi)
        return (lo, hi - max(0.0, o_hi))

    # Events and systems

    def events(self) -> list[Noted[list[str]]]:
        """Return the events, one line per step between ``start`` and ``stop``."""
        steps = [[lift_off(k), f"apex_{k}", touchdown(k)] for k in range(1, self.params.steps + 1)]
        return [
            Noted(["start"], "per step k: lift_off_k, apex_k, touchdown_k"),
            *(Noted(step) for step in steps),
            Noted(["stop"]),
        ]

    def systems(self) -> Noted[dict[str, Noted[System]]]:
        """Return the CM pendulums (LIPM: ``kp = −ω²``, ``y_set`` the ZMP) and the soles."""
        p = self.params
        w2 = p.omega**2
        lipm = System(kp=rounded(-w2), kd=0.0)
        forward = System(kp=rounded(p.foot_x_kp), kd=rounded(p.foot_x_kd))
        height = System(kp=rounded(p.foot_kp), kd=rounded(p.foot_kd))
        if self.regions is None:
            systems = {
                "cm_x": Noted(lipm, "forward CM, LIPM: y_set is the ZMP"),
                "cm_y": Noted(lipm, "lateral CM, LIPM"),
                "left_foot_x": Noted(forward, "swing sole, forward"),
                "left_foot_z": Noted(height, "swing sole, height"),
                "right_foot_x": Noted(forward),
                "right_foot_z": Noted(height),
            }
        else:
            forward_x = System(kp=forward.kp, kd=forward.kd, axis="x")
            forward_y = System(kp=forward.kp, kd=forward.kd, axis="y")
            systems = {
                "cm_x": Noted(
                    System(kp=lipm.kp, kd=lipm.kd, axis="x"), "forward CM, LIPM: y_set is the ZMP"
                ),
                "cm_y": Noted(System(kp=lipm.kp, kd=lipm.kd, axis="y"), "lateral CM, LIPM"),
                "left_foot_x": Noted(forward_x, "swing sole, forward"),
                "left_foot_y": Noted(forward_y, "swing sole, lateral (the forward gains)"),
                "left_foot_z": Noted(height, "swing sole, height"),
                "right_foot_x": Noted(forward_x),
                "right_foot_y": Noted(forward_y),
                "right_foot_z": Noted(height),
            }
        return Noted(
            systems, f"ω² = g/z = {number_text(w2)} 1/s² at z = {number_text(p.cm_height)} m"
        )

    # Activities

    def _handover(self, axis: str, i: int) -> PolygonRegion:
        """Return the handover region at the start of phase ``i`` (a lift-off).

        The nominal CM (ξ + η) / 2 ± ``cm_position_tolerance``, its capture point
        ξ ± ``capture_point_tolerance``.
        """
        p = self.params
        xi, eta = self.nominal[axis].xi[i], self.nominal[axis].eta[i]
        return _capture_region(
            (xi + eta) / 2, xi, p.cm_position_tolerance, p.capture_point_tolerance, p.omega
        )

    def _rest(self, centre: float) -> BoxRegion:
        """Return the CM at rest over ``centre`` [m] within the rest tolerances."""
        dy, dv = self.params.rest_position_tolerance, self.params.rest_velocity_tolerance
        return box((centre - dy, centre + dy), (-dv, dv))

    def initial_activities(self) -> list[Noted[Activity]]:
        """Return the initial double support: from rest over the origin to the first lift-off."""
        p = self.params
        behind_x, ahead_x = p.zmp_reach_x(p.zmp_margin)
        half_y = p.foot_width / 2 - p.zmp_margin
        base = {
            "x": (-behind_x, ahead_x),
            "y": (self.feet.y_right - half_y, self.feet.y_left + half_y),
        }
        shifts = [
            Activity(
                name=f"shift_cm_{axis}",
                system=f"cm_{axis}",
                start="start",
                finish=lift_off(1),
                setpoint_limits=setpoints(base[axis]),
                goal=self._handover(axis, 0),
                init=self._rest(0.0),
            )
            for axis in ("y", "x")
        ]
        note = ("Initial double support: shift the CM from rest towards the left foot.",)
        return [Noted(shifts[0], above=note), Noted(shifts[1])]

    def cm_activities(self, k: int) -> list[Activity]:
        """Return step ``k``'s CM activities: per axis (y, x) its single and double support.

        The single support's goal is capturable: the CM between the feet and its capture
        point inside the double support's base. The double support ends in the next
        lift-off's handover region, or at rest over the feet after the last step.
        """
        p, feet = self.params, self.feet
        ss, ds = 2 * (k - 1), 2 * (k - 1) + 1  # phase indices
        last = k == p.steps
        out = []
        for axis in ("y", "x"):
            ss_phase, ds_phase = self.phases[axis][ss], self.phases[axis][ds]
            lo_foot, hi_foot = (
                (feet.x[k - 1], feet.x[k]) if axis == "x" else (feet.y_right, feet.y_left)
            )
            ds_box = self.double_support_zmp(axis, k)
            if lo_foot == hi_foot:  # the feet side by side (--final-step together): the soles
                lo_foot, hi_foot = ds_box
            capturable = _capturable_region((lo_foot, hi_foot), ds_box, p.omega)
            ds_goal = self._rest(ds_phase.zmp) if last else self._handover(axis, ds + 1)
            single = Activity(
                name=f"single_{k}_cm_{axis}",
                system=f"cm_{axis}",
                start=lift_off(k),
                finish=touchdown(k),
                setpoint_limits=setpoints(ss_phase.zmp_box),
                goal=capturable,
                init=self._handover(axis, ss),
                next=f"double_{k}_cm_{axis}",
            )
            double = Activity(
                name=f"double_{k}_cm_{axis}",
                system=f"cm_{axis}",
                start=touchdown(k),
                finish="stop" if last else lift_off(k + 1),
                setpoint_limits=setpoints(ds_box),
                goal=ds_goal,
            )
            out += [self._in_frame(k - 1, single), self._in_frame(k, double)]
        return out

    def swing_activities(self, k: int) -> list[Activity]:
        """Return step ``k``'s swing foot: forward to the new footprint, up to the apex, down.

        The descent aims at a sinking foot (``landing_velocity``), not a still one: a PD
        that converges settles on its setpoint, and the setpoint QP, pulling the end state
        to the goal's centre, would pick one that hovers a fraction of a millimetre above
        the floor and never touches down.
        """
        p, feet = self.params, self.feet
        swing = feet.swing(k)
        x0, x1 = feet.previous_x(k), feet.x[k]
        tp, tv = p.foot_position_tolerance, p.foot_velocity_tolerance
        h, sink = p.swing_height, p.landing_velocity
        z_limits = setpoints((0.0, h + tp))
        # With foothold regions the swing is in the frame of the landing before it, where
        # the foot's old footprint sits at its nominal point minus that landing's offset.
        (ax_lo, ax_hi), (bx_lo, bx_hi) = self.offsets(k, "x"), self.offsets(k - 1, "x")
        lateral = [] if self.regions is None else [self._lateral_swing(k)]
        forward = Activity(
            name=f"swing_{k}_x",
            system=f"{swing}_foot_x",
            start=lift_off(k),
            finish=touchdown(k),
            setpoint_limits=setpoints((min(x0 - bx_hi, x1 + ax_lo), x1 + ax_hi + p.foot_x_reach)),
            goal=box((x1 - tp, x1 + tp), (-tv, tv)),
            init=box((x0 - tp - bx_hi, x0 + tp - bx_lo), (-tv, tv)),
        )
        return [
            self._in_frame(k - 1, forward),
            *lateral,
            Activity(
                name=f"lift_{k}",
                system=f"{swing}_foot_z",
                start=lift_off(k),
                finish=f"apex_{k}",
                setpoint_limits=z_limits,
                goal=box((h - tp, h + tp), (-tv, tv)),
                init=box((-tp / 2, tp / 2), (-tv, tv)),
                next=f"lower_{k}",
            ),
            Activity(
                name=f"lower_{k}",
                system=f"{swing}_foot_z",
                start=f"apex_{k}",
                finish=touchdown(k),
                setpoint_limits=z_limits,
                goal=box((-tp / 2, tp / 2), (-tv - sink, tv - sink)),
            ),
        ]

    def _lateral_swing(self, k: int) -> Activity:
        """Return step ``k``'s lateral swing (foothold regions only): the foot held on its line.

        It starts at the foot's lateral footprint widened by the previous landing's region
        (the frame's shift), ends at the footprint ± the goal tolerance (the compiler
        widens that goal by this landing's region), and its setpoints cover every start
        and landing.
        """
        p, feet = self.params, self.feet
        y0 = feet.lateral(feet.swing(k))
        tp, tv = p.foot_position_tolerance, p.foot_velocity_tolerance
        (a_lo, a_hi), (b_lo, b_hi) = self.offsets(k, "y"), self.offsets(k - 1, "y")
        lateral = Activity(
            name=f"swing_{k}_y",
            system=f"{feet.swing(k)}_foot_y",
            start=lift_off(k),
            finish=touchdown(k),
            setpoint_limits=setpoints((y0 + min(a_lo, -b_hi), y0 + max(a_hi, -b_lo))),
            goal=box((y0 - tp, y0 + tp), (-tv, tv)),
            init=box((y0 - tp - b_hi, y0 + tp - b_lo), (-tv, tv)),
        )
        return self._in_frame(k - 1, lateral)

    def step_note(self, k: int) -> str:
        """Return the comment above step ``k``'s activities: which foot goes where."""
        feet = self.feet
        swing = feet.swing(k)
        stance = "left" if swing == "right" else "right"
        return (
            f"Step {k}: {swing} foot swings from x = {number_text(feet.previous_x(k))} to "
            f"{number_text(feet.x[k])} m; {stance} foot in stance."
        )

    def step_activities(self, k: int) -> list[Noted[Activity]]:
        """Return step ``k``'s activities (CM, then the swing foot), under its comment."""
        first, *rest = self.cm_activities(k) + self.swing_activities(k)
        return [Noted(first, above=(self.step_note(k),)), *(Noted(a) for a in rest)]

    # Constraints

    def initial_constraint(self) -> Noted[Constraint]:
        """Return the initial double support's duration: ``start`` to the first lift-off."""
        p = self.params
        return between(
            "start",
            lift_off(1),
            p.initial_double_support_min,
            p.initial_double_support_max,
            "initial double support",
        )

    def single_support_constraint(self, k: int) -> Noted[Constraint]:
        """Return step ``k``'s single support duration: lift-off to touchdown."""
        p = self.params
        return between(
            lift_off(k),
            touchdown(k),
            p.single_support_min,
            p.single_support_max,
            f"single support {k}",
        )

    def swing_phase_constraints(self, k: int) -> list[Noted[Constraint]]:
        """Return the durations of step ``k``'s lift and descent (``swing_phase_min`` each)."""
        p = self.params
        longest = p.single_support_max - p.swing_phase_min
        return [
            between(lift_off(k), f"apex_{k}", p.swing_phase_min, longest),
            between(f"apex_{k}", touchdown(k), p.swing_phase_min, longest),
        ]

    def double_support_constraints(self, k: int) -> list[Noted[Constraint]]:
        """Return the double support after step ``k`` (not the last) and the cadence.

        The cadence (lift-off to lift-off, touchdown to touchdown) also stands for what
        the compiler's one interval per activity cannot say: a short swing needs a longer
        double support after it (the lateral pendulum must cross over), see
        docs/walking.md.
        """
        p = self.params
        return [
            between(
                touchdown(k),
                lift_off(k + 1),
                p.double_support_min,
                p.double_support_max,
                f"double support {k}",
            ),
            between(
                lift_off(k), lift_off(k + 1), p.step_duration_min, p.step_duration_max, f"step {k}"
            ),
            between(touchdown(k), touchdown(k + 1), p.step_duration_min, p.step_duration_max),
        ]

    def final_constraint(self) -> Noted[Constraint]:
        """Return the final double support's duration: the last touchdown to ``stop``."""
        p = self.params
        return between(
            touchdown(p.steps),
            "stop",
            p.final_double_support_min,
            p.final_double_support_max,
            "final double support",
        )

    def step_constraints(self, k: int) -> list[Noted[Constraint]]:
        """Return step ``k``'s constraints: its single support, swing phases, and after it."""
        after = (
            self.double_support_constraints(k)
            if k < self.params.steps
            else [self.final_constraint()]
        )
        return [self.single_support_constraint(k), *self.swing_phase_constraints(k), *after]


def gait_command(
    params: GaitParameters,
    name: str,
    robot: str | None = None,
    default: GaitParameters | None = None,
    regions: FootholdRegions | None = None,
    final_step: str = "ahead",
) -> str:
    """Return the ``qsp-compile gait`` command line that generates this plan.

    Only the parameters that differ from their defaults are given.

    Args:
        params: the gait parameters.
        name: the plan's name.
        robot: the ``--robot`` the plan was sized to, None for none.
        default: the parameters the options change (the robot's sizes), None for
            :class:`GaitParameters`' defaults.
        regions: the ``--foothold-region``, None for none.
        final_step: the ``--final-step`` (:data:`FINAL_STEPS`), given only when not
            ``ahead``.

    Returns:
        The command, e.g. ``qsp-compile gait --steps 10 --name walk -o plans/walk.yaml``.
    """
    default = default or GaitParameters()
    options = [] if robot is None else [f"--robot {robot}"]
    if regions is not None:
        options.append(f"--foothold-region {regions.text}")
        if regions.away:
            options.append("--foothold-sides away")
    if final_step != "ahead":
        options.append(f"--final-step {final_step}")
    for f in fields(params):
        value = getattr(params, f.name)
        if value != getattr(default, f.name):
            options.append(f"--{f.name.replace('_', '-')} {value:g}")
    return " ".join(["qsp-compile gait", *options, f"--name {name}", f"-o plans/{name}.yaml"])


def gait_plan(
    params: GaitParameters,
    name: str,
    robot: str | None = None,
    default: GaitParameters | None = None,
    regions: FootholdRegions | None = None,
    final_step: str = "ahead",
) -> CommentedPlan:
    """Return the plan of a straight walk (deterministic), with its file's comments.

    Args:
        params: the gait parameters (validated on construction).
        name: the plan's name (letters, digits, ``_``, ``-``, ``.``).
        robot: the robot the parameters were sized to (``--robot``), for the header.
        default: its sizes (:func:`robot_gait_defaults`), for the header's command.
        regions: foothold regions (``--foothold-region``), None for fixed footholds.
        final_step: how the last step lands (``--final-step``, :data:`FINAL_STEPS`):
            ``ahead`` (a step ahead) or ``together`` (alongside the stance foot).

    Returns:
        The validated plan; its comments include a header saying how it was generated.

    Raises:
        ValueError: ``name`` is not a valid plan name, the initial double support is
            too short to launch the walk, or ``final_step`` is unknown.
    """
    validate_plan_name(name)
    walk = Walk.of(params, regions, final_step)
    n = params.steps
    activities = walk.initial_activities()
    constraints = [walk.initial_constraint()]
    for k in range(1, n + 1):
        activities += walk.step_activities(k)
        constraints += walk.step_constraints(k)
    return commented_plan(
        header=[
            f"Generated by chekhov_compile.gait ({n}-step walk); do not edit, regenerate with:",
            f"  {gait_command(params, name, robot, default, regions, final_step)}",
            "Per step k: double support -> lift_off_k -> single support (swing foot up to",
            "apex_k, then down) -> touchdown_k -> double support. CM systems in LIPM form",
            "(y_set is the ZMP); lift-off regions bound position and capture point y + y'/ω.",
            *_regions_header(walk),
            *_final_step_header(walk),
        ],
        name=name,
        description=(
            f"Straight walk, {n} step(s) of {number_text(params.step_length)} m, right foot first."
        ),
        control_period=Noted(rounded(params.control_period), "[s]"),
        events=walk.events(),
        systems=walk.systems(),
        activities=activities,
        constraints=constraints,
        footholds=walk.footholds(),
    )


#: The header's last lines on the double supports' ZMP spans, by the regions' sides.
_SHRUNK_SPANS_NOTE = [
    "The double supports' ZMP spans are shrunk on the back foot's side by the offset",
    "that moves it inwards (they hold for every landing, still an exact translate); a",
    "swing starts anywhere the previous region leaves its foot (init and y_set widened).",
]
_AWAY_SPANS_NOTE = [
    "The double supports' ZMP spans are the fixed footholds' (no offset moves the back",
    "foot nearer); a swing starts anywhere the previous region leaves its foot (init",
    "and y_set widened).",
]


def _final_step_header(walk: Walk) -> list[str]:
    """Return the header lines on a last step alongside ([] for the default, ``ahead``)."""
    if not walk.together:
        return []
    return [
        "The last step lands alongside the stance foot (--final-step together): the walk",
        "stops with the feet side by side, and the final double support's ZMP spans are a",
        "box inside the two soles' hull, as in the initial double support.",
    ]


def _regions_header(walk: Walk) -> list[str]:
    """Return the header lines that say what the foothold regions are ([] without them)."""
    regions = walk.regions
    if regions is None:
        return []
    clipped = sorted({clip for k in range(1, walk.params.steps + 1) for clip in walk.region(k)[1]})
    if regions.away:
        sides = [
            f"Foothold regions: landing k may be offset by x in [0, {regions.dx:g}] (forward),",
            f"y in [0, {regions.dy:g}] m outwards (away from the back foot: --foothold-sides",
            "away) from its nominal point, relative to where",
        ]
    else:
        sides = [
            f"Foothold regions: landing k may be offset by x in [-{regions.dx:g}, {regions.dx:g}],",
            f"y in [-{regions.dy:g}, {regions.dy:g}] m from its nominal point, relative to where",
        ]
    return [
        *sides,
        "the landing before it was; the activities after it are in its frame (foothold:)",
        "and the compiler widens the goals that end at it (the single support, the swing).",
        "Clipped by the leg's reach (a sole lands at most "
        f"{number_text(regions.max_step)} m ahead of the other, both legs",
        f"straight) and self-collision (soles' inner edges at least {MIN_SOLE_GAP:g} m apart):",
        "  " + ("; ".join(clipped) if clipped else "nothing clipped") + ".",
        *(_AWAY_SPANS_NOTE if regions.away else _SHRUNK_SPANS_NOTE),
    ]


def generate_gait(
    params: GaitParameters,
    name: str,
    robot: str | None = None,
    default: GaitParameters | None = None,
    regions: FootholdRegions | None = None,
    final_step: str = "ahead",
) -> str:
    """Return the YAML text of a straight walk: :func:`gait_plan` written once.

    Args:
        params: the gait parameters (validated on construction).
        name: the plan's name (letters, digits, ``_``, ``-``, ``.``).
        robot: the robot the parameters were sized to (``--robot``), for the header.
        default: its sizes (:func:`robot_gait_defaults`), for the header's command.
        regions: foothold regions (``--foothold-region``), None for fixed footholds.
        final_step: how the last step lands (``--final-step``, :data:`FINAL_STEPS`).

    Returns:
        The plan, with a header comment saying how it was generated.

    Raises:
        ValueError: see :func:`gait_plan`.
    """
    return gait_plan(params, name, robot, default, regions, final_step).yaml()

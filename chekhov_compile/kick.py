"""Kick generator: a walk to a rolling ball and a kick timed to its arrival (QSP).

The plan is the walk of :class:`chekhov_compile.gait.Walk` with ``steps + 1`` steps whose
last step is a kick: the swing foot is lifted (``lift_off_K`` to ``apex_K``, its forward
position held), swung forward fast through the kick point (``apex_K`` to ``kick``, a
foot-x activity whose goal is at the contact position with a forward velocity of at least
``kick_speed``), then braked and set down on the step's footprint (``kick`` to
``touchdown_K``); the CM activities of the step and the final double support, which
brings the CM to rest between the feet, are the walk's own.

The ball is the world's: a contingent link ``start => ball_arrives in [l, u]`` with
``l, u = (1 ∓ arrival_window) × the nominal time of the kick``, observed early (the plant
predicts the arrival ``lead`` ahead within ``± accuracy``: the ball's speed is measured
as it rolls), and the requirements ``|t(kick) − t(ball_arrives)| ≤ kick_tolerance`` and
``t(ball_arrives) − t(apex_K)`` in ``[kick_min + kick_tolerance, kick_max −
kick_tolerance]`` (the swing starts a swing before the ball, so that every kick time the
ball allows is one the swing can take; dynamic controllability then needs roughly
``accuracy + kick_tolerance ≤ (kick_max − kick_min) / 2``). The
walk's flexibility absorbs the window: the initial weight shift and each step's double
support stretch or shrink (within the gait's bounds) once the prediction is known; the
compiler's dynamic-controllability check (:mod:`chekhov_compile.contingent`, with the
early-observation rule of :func:`chekhov_compile.dc.with_prediction`) proves that some
strategy meets every constraint whatever the ball does inside its window.

The ``kick`` event is where the foot reaches the contact position: the ball's centre is
then where the foot's collision geoms, the sole at the swing height, first meet it (the
home biped's kick plate: 0.13 + 0.11 m ahead of the sole centre; the Booster T1's foot
box: 0.11 + 0.106 m), at the sole's lateral position (the run's ``--ball-arrival`` puts
the kick point there: ``chekhov_run.plants.biped.ball.kick_reach``).

:func:`kick_plan` assembles the walk's parts (its events, systems, steps and the kick
step's CM activities and supports) with the kick's (:func:`kick_activities`,
:func:`kick_constraints`) into one :class:`~chekhov_compile.plan.Plan` model, written once
by :func:`chekhov_compile.plan.writing.plan_yaml`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

from chekhov_compile.gait import (
    GaitParameters,
    Walk,
    between,
    box,
    lift_off,
    number_text,
    rounded,
    setpoints,
    touchdown,
    validate_plan_name,
)
from chekhov_compile.plan import Activity, Constraint, Observation
from chekhov_compile.plan.writing import CommentedPlan, Noted, commented_plan

if TYPE_CHECKING:
    from chekhov_run.plants.biped.robot import Robot

__all__ = [
    "BALL_EVENT",
    "KICK_EVENT",
    "KickParameters",
    "generate_kick",
    "kick_activities",
    "kick_command",
    "kick_constraints",
    "kick_plan",
    "nominal_kick_time",
    "robot_kick_defaults",
]

#: The event at which the kicking foot reaches the contact position.
KICK_EVENT = "kick"
#: The contingent event: the ball at the kick point (the world picks when).
BALL_EVENT = "ball_arrives"


@dataclass(frozen=True)
class KickParameters:
    """Parameters of the kick step and the ball's window; the defaults fit our biped.

    Every field is an option of ``qsp-compile gait --kick`` (underscores become dashes).
    Why the defaults are what they are, with the measurements behind them: docs/kick.md,
    "The plan".

    Attributes:
        kick_speed: least forward speed of the foot at the contact position [m/s];
            default 1.5.
        kick_speed_max: largest forward speed of the foot there [m/s]; default 2.5.
        kick_velocity_setpoint: largest velocity setpoint of the fast swing [m/s];
            default 2.5.
        contact_offset: where the sole centre meets the ball, ahead of the stance foot's
            sole centre [m] (0: passing it, at the swing's fastest); default 0.
        kick_position_tolerance: half-width in position of the kick's goal [m];
            default 0.02.
        follow_overshoot: how far past the footprint the braking swing's position
            setpoint may go [m] (a PD aimed past it brakes the foot in time); default 0.1.
        lift_min: shortest lift of the kicking foot (lift-off to apex) [s]; default 0.2.
        lift_max: longest lift [s]; default 0.4.
        kick_min: shortest fast swing (apex to kick) [s]; default 0.1.
        kick_max: longest fast swing [s]; default 0.2.
        follow_min: shortest braking and setting down (kick to touchdown) [s];
            default 0.2.
        follow_max: longest braking and setting down [s]; default 0.4.
        kick_tolerance: largest |t(kick) − t(ball_arrives)| [s]; default 0.02.
        arrival_window: half-width of the ball's arrival window [1], a fraction of the
            nominal time of the kick, in (0, 1); default 0.16.
        lead: how long before its arrival the plant predicts the ball [s]; default 2.3.
        accuracy: the prediction's worst error [s], at most lead; default 0.01.
        impact_allowance: what the ball's impact may do to the kicking foot in the few ms
            before the kick's tick [m/s]: take this much of its forward speed and give it
            this much vertical speed; in [0, kick_speed); default 0.5. The kick's goal
            reaches down to ``kick_speed − impact_allowance`` and the carried foot's
            vertical velocity goal widens by it.
        kick_height: the kicking sole's height above the floor from the apex through the
            kick [m]; default: the gait's swing height (``qsp-compile gait --robot R
            --kick`` sizes it to the robot's foot: :func:`robot_kick_defaults`).
    """

    kick_speed: float = 1.5  # [m/s]
    kick_speed_max: float = 2.5  # [m/s]
    kick_velocity_setpoint: float = 2.5  # [m/s]
    contact_offset: float = 0.0  # [m]
    kick_position_tolerance: float = 0.02  # [m]
    follow_overshoot: float = 0.1  # [m]
    lift_min: float = 0.2  # [s]
    lift_max: float = 0.4  # [s]
    kick_min: float = 0.1  # [s]
    kick_max: float = 0.2  # [s]
    follow_min: float = 0.2  # [s]
    follow_max: float = 0.4  # [s]
    kick_tolerance: float = 0.02  # [s]
    arrival_window: float = 0.16
    lead: float = 2.3  # [s]
    accuracy: float = 0.01  # [s]
    impact_allowance: float = 0.5  # [m/s]
    kick_height: float | None = None  # [m]

    def __post_init__(self) -> None:
        """Validate the parameters.

        Raises:
            ValueError: a parameter is out of range; the message names it and its range.
        """
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name == "kick_height":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value}")
            if f.name != "contact_offset" and value <= 0:
                raise ValueError(f"{f.name} must be positive, got {value}")
        for phase in ("lift", "kick", "follow"):
            lo, hi = getattr(self, f"{phase}_min"), getattr(self, f"{phase}_max")
            if lo > hi:
                raise ValueError(f"{phase}_min {lo} s is greater than {phase}_max {hi} s")
        if self.kick_speed >= self.kick_speed_max:
            raise ValueError(
                f"kick_speed {self.kick_speed} m/s must be below kick_speed_max "
                f"{self.kick_speed_max} m/s"
            )
        if not 0.0 <= self.impact_allowance < self.kick_speed:
            raise ValueError(
                f"impact_allowance {self.impact_allowance} m/s must be in [0, kick_speed "
                f"{self.kick_speed} m/s)"
            )
        if not self.arrival_window < 1:
            raise ValueError(f"arrival_window must be in (0, 1), got {self.arrival_window}")
        if self.accuracy > self.lead:
            raise ValueError(
                f"accuracy {self.accuracy} s must not exceed lead {self.lead} s (a prediction "
                "needs 0 < accuracy <= lead)"
            )


def nominal_kick_time(gait: GaitParameters, kick: KickParameters) -> float:
    """Return when the kick happens in the nominal walk: every phase at its window's middle [s].

    ``gait.steps`` walking steps before the kick step.
    """

    def mid(lo: float, hi: float) -> float:
        return (lo + hi) / 2

    g = gait
    step = mid(g.single_support_min, g.single_support_max) + mid(
        g.double_support_min, g.double_support_max
    )
    return (
        mid(g.initial_double_support_min, g.initial_double_support_max)
        + g.steps * step
        + mid(kick.lift_min, kick.lift_max)
        + mid(kick.kick_min, kick.kick_max)
    )


def kick_command(
    gait: GaitParameters,
    kick: KickParameters,
    name: str,
    robot: str | None = None,
    sized: tuple[GaitParameters, KickParameters] | None = None,
) -> str:
    """Return the ``qsp-compile gait --kick`` command that generates this plan.

    Only the parameters that differ from their defaults are given (``--steps`` always):
    with ``robot`` (``--robot``), the defaults are its sizes ``sized``
    (:func:`~chekhov_compile.gait.robot_gait_defaults`, :func:`robot_kick_defaults`).
    """
    options = [f"--steps {gait.steps}"]
    if robot is not None:
        options.insert(0, f"--robot {robot}")
    gait_default, kick_default = sized or (GaitParameters(), KickParameters())
    for params, default in ((gait, gait_default), (kick, kick_default)):
        for f in fields(params):
            value = getattr(params, f.name)
            if f.name != "steps" and value != getattr(default, f.name):
                options.append(f"--{f.name.replace('_', '-')} {value:g}")
    return " ".join(
        ["qsp-compile gait --kick", *options, f"--name {name}", f"-o plans/{name}.yaml"]
    )


def kick_activities(walk: Walk, kick: KickParameters) -> list[Activity]:
    """Return the kicking foot's activities in the walk's last step.

    Forward: held while it is lifted (``poise``), swung through the contact position at
    ``kick_speed`` or more (``kick``), braked and set down on the footprint (``follow``).
    Height: lifted (``lift``), carried at the swing height through the kick (``carry``),
    set down (``lower``). The ball's impact just before the kick's tick may take
    ``impact_allowance`` of the foot's forward speed and give it as much vertical speed:
    the kick's goal and the carried foot's goal allow for it.

    Args:
        walk: the walk whose last step kicks.
        kick: the kick's parameters.
    """
    gait, feet = walk.params, walk.feet
    k = gait.steps
    swing = feet.swing(k)
    x0, x1 = feet.previous_x(k), feet.x[k]  # where the kicking foot stands, lands [m]
    contact = feet.x[k - 1] + kick.contact_offset  # the sole at the ball [m]
    tp, tv = gait.foot_position_tolerance, gait.foot_velocity_tolerance
    h, sink = _kick_height(gait, kick), gait.landing_velocity
    cp, hit = kick.kick_position_tolerance, kick.impact_allowance
    hold = box((x0 - tp, x0 + tp), (-tv, tv))
    up = box((h - tp, h + tp), (-tv, tv))
    up_hit = box((h - tp, h + tp), (-tv - hit, tv + hit))
    strike = box((contact - cp, contact + cp), (kick.kick_speed - hit, kick.kick_speed_max))
    z_limits = setpoints((0.0, h + tp))
    foot_x, foot_z = f"{swing}_foot_x", f"{swing}_foot_z"
    apex, down = f"apex_{k}", touchdown(k)
    return [
        Activity(
            name=f"poise_{k}_x",
            system=foot_x,
            start=lift_off(k),
            finish=apex,
            setpoint_limits=setpoints((x0, x0)),
            goal=hold,
            init=hold,
        ),
        Activity(
            name=f"kick_{k}_x",
            system=foot_x,
            start=apex,
            finish=KICK_EVENT,
            setpoint_limits=setpoints((x0, x1), (0.0, kick.kick_velocity_setpoint)),
            goal=strike,
            init=hold,
        ),
        Activity(
            name=f"follow_{k}_x",
            system=foot_x,
            start=KICK_EVENT,
            finish=down,
            setpoint_limits=setpoints((contact, x1 + kick.follow_overshoot)),
            goal=box((x1 - tp, x1 + tp), (-tv, tv)),
            init=strike,
        ),
        Activity(
            name=f"lift_{k}",
            system=foot_z,
            start=lift_off(k),
            finish=apex,
            setpoint_limits=z_limits,
            goal=up,
            init=box((-tp / 2, tp / 2), (-tv, tv)),
            next=f"carry_{k}",
        ),
        Activity(
            name=f"carry_{k}",
            system=foot_z,
            start=apex,
            finish=KICK_EVENT,
            setpoint_limits=z_limits,
            goal=up_hit,
        ),
        Activity(
            name=f"lower_{k}",
            system=foot_z,
            start=KICK_EVENT,
            finish=down,
            setpoint_limits=z_limits,
            goal=box((-tp / 2, tp / 2), (-tv - sink, tv - sink)),
            init=up_hit,
        ),
    ]


def _kick_height(gait: GaitParameters, kick: KickParameters) -> float:
    """The kicking sole's height through the kick [m]: ``kick_height``, else the swing height."""
    return gait.swing_height if kick.kick_height is None else kick.kick_height


def robot_kick_defaults(robot: Robot) -> dict[str, Any]:
    """Return the kick's parameters sized to a described robot (``--robot R --kick``).

    ``kick_height``: the lowest sole height at which a foot's front collision geom spans
    the ball's centre, so that the foot pushes the ball through its centre, horizontally
    (``ball.kick_height_for``: ``r − z₁``, z₁ that geom's top above the sole; the larger
    of the two feet), rounded up to the millimetre; nothing when that is at or below the
    default swing height (the home biped's plate reaches 16 cm). Every other kick
    parameter keeps its default.
    """
    from chekhov_run.plants.biped.ball_scene import kick_height_for  # MuJoCo: only here

    needed = max(kick_height_for(foot, robot) for foot in ("left", "right"))
    height = math.ceil(round(needed * 1000.0, 6)) / 1000.0  # [m] up to the millimetre
    return {"kick_height": height} if height > GaitParameters().swing_height else {}


def _kick_note(walk: Walk, kick: KickParameters) -> tuple[str, str]:
    """Return the comment above the kick step's activities: which foot goes where, how fast."""
    feet, k = walk.feet, walk.params.steps
    contact = feet.x[k - 1] + kick.contact_offset
    return (
        f"Step {k}, the kick: the {feet.swing(k)} foot is lifted at x = "
        f"{number_text(feet.previous_x(k))} m, swung",
        f"through x = {number_text(contact)} m at >= {number_text(kick.kick_speed)} m/s "
        f"({number_text(kick.kick_speed - kick.impact_allowance)} after the ball's impact) and set "
        f"down at {number_text(feet.x[k])} m.",
    )


def _walk_before(walk: Walk) -> GaitParameters:
    """Return the parameters of the walk before its last step, the kick step."""
    return replace(walk.params, steps=walk.params.steps - 1)


def kick_constraints(walk: Walk, kick: KickParameters) -> list[Noted[Constraint]]:
    """Return the kick step's own durations, the ball's contingent link and its meeting.

    Args:
        walk: the walk whose last step kicks.
        kick: the kick's parameters.
    """
    k = walk.params.steps
    apex = f"apex_{k}"
    t_nom = nominal_kick_time(_walk_before(walk), kick)
    lo, hi = (1 - kick.arrival_window) * t_nom, (1 + kick.arrival_window) * t_nom
    observation = Observation(lead=rounded(kick.lead), accuracy=rounded(kick.accuracy))
    link = {"from": "start", "to": BALL_EVENT, "min": rounded(lo), "max": rounded(hi)}
    ball = Constraint.model_validate({**link, "contingent": True, "observation": observation})
    ball_note = (
        f"The ball arrives {number_text(lo)} to {number_text(hi)} s after the start (the "
        f"nominal kick at {number_text(t_nom)} s ± {number_text(100 * kick.arrival_window)} %),",
        f"predicted {number_text(kick.lead)} s ahead within ± {number_text(kick.accuracy)} s.",
    )
    return [
        between(lift_off(k), apex, kick.lift_min, kick.lift_max, "the kicking foot lifted"),
        between(apex, KICK_EVENT, kick.kick_min, kick.kick_max, "the fast swing"),
        between(KICK_EVENT, touchdown(k), kick.follow_min, kick.follow_max, "braked and set down"),
        Noted(ball, above=ball_note),
        between(
            KICK_EVENT,
            BALL_EVENT,
            -kick.kick_tolerance,
            kick.kick_tolerance,
            "the foot meets the ball",
        ),
        # The swing starts when the ball is a swing away: then every kick time the ball
        # allows is one the swing can take (an apex timed alone may leave it none).
        between(
            apex,
            BALL_EVENT,
            kick.kick_min + kick.kick_tolerance,
            kick.kick_max - kick.kick_tolerance,
            "the swing starts a swing before the ball",
        ),
    ]


def _check_kick(walk: Walk, kick: KickParameters) -> None:
    """Raise ``ValueError`` when the kick does not fit the walk or the ball's window."""
    feet, k = walk.feet, walk.params.steps
    x0, x1 = feet.previous_x(k), feet.x[k]
    contact = feet.x[k - 1] + kick.contact_offset
    if not x0 < contact < x1:
        raise ValueError(
            f"contact_offset {kick.contact_offset} m puts the contact at {contact:g} m, "
            f"outside the kicking foot's swing from {x0:g} to {x1:g} m"
        )
    earliest = (1 - kick.arrival_window) * nominal_kick_time(_walk_before(walk), kick)
    if kick.lead > earliest:
        raise ValueError(
            f"lead {kick.lead} s is longer than the ball's earliest arrival {earliest:.3f} s: "
            "the prediction would come before the start"
        )
    if kick.kick_min + kick.kick_tolerance >= kick.kick_max - kick.kick_tolerance:
        raise ValueError(
            f"kick_tolerance {kick.kick_tolerance} s leaves the swing [{kick.kick_min}, "
            f"{kick.kick_max}] s no start before the ball: it must be below half its width"
        )


def kick_plan(
    gait: GaitParameters,
    kick: KickParameters,
    name: str,
    robot: str | None = None,
    sized: tuple[GaitParameters, KickParameters] | None = None,
) -> CommentedPlan:
    """Return the plan of a walk of ``gait.steps`` steps and a kick, with its file's comments.

    The walk of :class:`~chekhov_compile.gait.Walk` with one more step, the kick step: its
    CM activities and its single and final double supports are the walk's; its foot's
    activities and its lift are the kick's (:func:`kick_activities`,
    :func:`kick_constraints`). A robot's plan (``qsp-compile gait --robot R --kick``) is
    the same with the gait sized to the robot (:func:`~chekhov_compile.gait.robot_gait_defaults`:
    sole, step width and length, CM height); where its foot meets the ball is the runtime's,
    from the foot's collision geoms at the kick's height (``ball.kick_reach``).

    Args:
        gait: the walk's parameters; ``steps`` walking steps come before the kick step.
        kick: the kick's and the ball's parameters.
        name: the plan's name.
        robot: the robot the plan was sized to (``--robot``), for the header.
        sized: its sizes as the gait's and the kick's parameters, for the header's command.

    Returns:
        The validated plan; its comments include a header saying how it was generated.

    Raises:
        ValueError: an invalid name, or parameters the walk or the kick cannot meet.
    """
    validate_plan_name(name)
    n = gait.steps
    k = n + 1  # the kick step
    walk = Walk.of(replace(gait, steps=k))
    _check_kick(walk, kick)
    events = walk.events()
    events[k] = Noted([lift_off(k), f"apex_{k}", KICK_EVENT, touchdown(k)])
    events[-1] = Noted(["stop", BALL_EVENT], "the world's: the ball at the kick point")
    activities = walk.initial_activities()
    constraints = [walk.initial_constraint()]
    for step in range(1, k):
        activities += walk.step_activities(step)
        constraints += walk.step_constraints(step)
    first, *rest = walk.cm_activities(k) + kick_activities(walk, kick)
    activities += [Noted(first, above=_kick_note(walk, kick)), *(Noted(a) for a in rest)]
    constraints += [walk.single_support_constraint(k), walk.final_constraint()]
    constraints += kick_constraints(walk, kick)
    return commented_plan(
        header=[
            f"Generated by chekhov_compile.kick ({n}-step walk and a kick); do not edit, "
            "regenerate with:",
            f"  {kick_command(gait, kick, name, robot, sized)}",
            f"The walk of chekhov_compile.gait ({k} steps); its last step kicks the ball, whose",
            "arrival the world picks (a contingent link, predicted ahead): the steps before",
            "stretch or shrink so that the foot meets the ball.",
        ],
        name=name,
        description=(
            f"Walk {n} step(s) to a rolling ball and kick it with the {walk.feet.swing(k)} foot."
        ),
        control_period=Noted(rounded(gait.control_period), "[s]"),
        events=events,
        systems=walk.systems(),
        activities=activities,
        constraints=constraints,
    )


def generate_kick(
    gait: GaitParameters,
    kick: KickParameters,
    name: str,
    robot: str | None = None,
    sized: tuple[GaitParameters, KickParameters] | None = None,
) -> str:
    """Return the YAML text of a walk and a kick: :func:`kick_plan` written once.

    Args:
        gait: the walk's parameters; ``steps`` walking steps come before the kick step.
        kick: the kick's and the ball's parameters.
        name: the plan's name.
        robot: the robot the plan was sized to (``--robot``), for the header.
        sized: its sizes as the gait's and the kick's parameters (the header's command
            gives what differs).

    Returns:
        The plan, with a header comment saying how it was generated.

    Raises:
        ValueError: see :func:`kick_plan`.
    """
    return kick_plan(gait, kick, name, robot, sized).yaml()

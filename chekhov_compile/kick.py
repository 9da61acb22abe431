"""Kick generator: a walk to a rolling ball and a kick timed to its arrival (QSP).

The plan is :func:`chekhov_compile.gait.generate_gait`'s walk of ``steps + 1`` steps whose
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
then ``plate reach + ball radius`` (0.13 + 0.11 m) ahead of the sole centre, at the sole's
lateral position (the run's ``--ball-arrival`` puts the kick point there,
``chekhov_run.wiring``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from chekhov_compile.gait import GaitParameters, _box, _footprints, _num, generate_gait

__all__ = ["KickParameters", "generate_kick", "kick_command", "nominal_kick_time"]


@dataclass(frozen=True)
class KickParameters:
    """Parameters of the kick step and the ball's window; the defaults fit our biped.

    Every field is an option of ``qsp-compile gait --kick`` (underscores become dashes).

    Attributes:
        kick_speed: least forward speed of the foot at the contact position [m/s].
        kick_speed_max: largest forward speed of the foot there [m/s].
        kick_velocity_setpoint: largest velocity setpoint of the fast swing [m/s].
        contact_offset: where the sole centre meets the ball, ahead of the stance foot's
            sole centre [m] (0: passing it, at the swing's fastest).
        kick_position_tolerance: half-width in position of the kick's goal [m].
        follow_overshoot: how far past the footprint the braking swing's position
            setpoint may go [m] (a PD aimed past it brakes the foot in time).
        lift_min: shortest lift of the kicking foot (lift-off to apex) [s].
        lift_max: longest lift [s].
        kick_min: shortest fast swing (apex to kick) [s].
        kick_max: longest fast swing [s].
        follow_min: shortest braking and setting down (kick to touchdown) [s].
        follow_max: longest braking and setting down [s].
        kick_tolerance: largest |t(kick) − t(ball_arrives)| [s].
        arrival_window: half-width of the ball's arrival window, a fraction of the
            nominal time of the kick.
        lead: how long before its arrival the plant predicts the ball [s].
        accuracy: the prediction's worst error [s].
        impact_allowance: what the ball's impact may do to the kicking foot in the few ms
            before the kick's tick [m/s]: take this much of its forward speed and give it
            this much vertical speed. The kick's goal reaches down to ``kick_speed −
            impact_allowance`` and the carried foot's vertical velocity goal widens by it.
            Measured on the biped: a ball path 3–16 mm short of the kick point meets the
            plate up to 8 ms before the kick's tick, and the foot loses 0.26–0.45 m/s and
            gains 0.25–0.35 m/s upwards; with no allowance 31 of 100 kicks then aborted at
            the kick (docs/kick.md).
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

    def __post_init__(self) -> None:
        """Validate the parameters.

        Raises:
            ValueError: a parameter is out of range; the message names it and its range.
        """
        for f in fields(self):
            value = getattr(self, f.name)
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


def kick_command(gait: GaitParameters, kick: KickParameters, name: str) -> str:
    """Return the ``qsp-compile gait --kick`` command that generates this plan.

    Only the parameters that differ from their defaults are given (``--steps`` always).
    """
    options = [f"--steps {gait.steps}"]
    for params, default in ((gait, GaitParameters()), (kick, KickParameters())):
        for f in fields(params):
            value = getattr(params, f.name)
            if f.name != "steps" and value != getattr(default, f.name):
                options.append(f"--{f.name.replace('_', '-')} {value:g}")
    return " ".join(
        ["qsp-compile gait --kick", *options, f"--name {name}", f"-o plans/{name}.yaml"]
    )


def _blocks(lines: list[str]) -> tuple[list[str], list[list[str]], list[str]]:
    """Split the walk's text: lines before the activities, activity blocks, the rest.

    A block is one activity (from its ``- name:`` line) or one comment line; the rest
    starts at ``constraints:``.
    """
    start = lines.index("activities:") + 1
    end = lines.index("constraints:")
    head, body, tail = lines[:start], lines[start:end], lines[end:]
    blocks: list[list[str]] = []
    for line in body:
        if line.startswith("  - name: ") or line.startswith("  # ") or not blocks:
            blocks.append([line])
        else:
            blocks[-1].append(line)
    return head, blocks, tail


def generate_kick(gait: GaitParameters, kick: KickParameters, name: str) -> str:
    """Return the YAML text of a walk of ``gait.steps`` steps and a kick (deterministic).

    Args:
        gait: the walk's parameters; ``steps`` walking steps come before the kick step.
        kick: the kick's and the ball's parameters.
        name: the plan's name.

    Returns:
        The plan, with a header comment saying how it was generated.

    Raises:
        ValueError: an invalid name, or parameters the walk or the kick cannot meet.
    """
    n = gait.steps
    k = n + 1  # the kick step
    walk = replace(gait, steps=k)
    text = generate_gait(walk, name)
    feet = _footprints(walk)
    swing = feet.swing(k)
    x0, x1 = feet.previous_x(k), feet.x[k]  # where the kicking foot stands, lands [m]
    contact = feet.x[k - 1] + kick.contact_offset  # the sole at the ball [m]
    if not x0 < contact < x1:
        raise ValueError(
            f"contact_offset {kick.contact_offset} m puts the contact at {contact:g} m, "
            f"outside the kicking foot's swing from {x0:g} to {x1:g} m"
        )
    t_nom = nominal_kick_time(gait, kick)
    lo, hi = (1 - kick.arrival_window) * t_nom, (1 + kick.arrival_window) * t_nom
    if kick.lead > lo:
        raise ValueError(
            f"lead {kick.lead} s is longer than the ball's earliest arrival {lo:.3f} s: the "
            "prediction would come before the start"
        )
    swing_lo = kick.kick_min + kick.kick_tolerance
    swing_hi = kick.kick_max - kick.kick_tolerance
    if swing_lo >= swing_hi:
        raise ValueError(
            f"kick_tolerance {kick.kick_tolerance} s leaves the swing [{kick.kick_min}, "
            f"{kick.kick_max}] s no start before the ball: it must be below half its width"
        )
    lines = text.rstrip("\n").split("\n")
    head, blocks, tail = _blocks(lines)
    replaced = {f"swing_{k}_x", f"lift_{k}", f"lower_{k}"}
    kept = [b for b in blocks if b[0].removeprefix("  - name: ") not in replaced]

    tp, tv = gait.foot_position_tolerance, gait.foot_velocity_tolerance
    h, sink = gait.swing_height, gait.landing_velocity
    cp = kick.kick_position_tolerance
    zero = (0.0, 0.0)
    hold = _box((x0 - tp, x0 + tp), (-tv, tv))
    up = _box((h - tp, h + tp), (-tv, tv))
    # The ball's impact just before the kick's tick slows the foot and lifts it.
    hit = kick.impact_allowance
    up_hit = _box((h - tp, h + tp), (-tv - hit, tv + hit))
    strike = _box((contact - cp, contact + cp), (kick.kick_speed - hit, kick.kick_speed_max))
    z_limits = _box((0.0, h + tp), zero)
    kick_blocks = [
        [
            f"  # Step {k}, the kick: the {swing} foot is lifted at x = {_num(x0)} m, swung",
            f"  # through x = {_num(contact)} m at >= {_num(kick.kick_speed)} m/s "
            f"({_num(kick.kick_speed - hit)} after the ball's impact) and set down at "
            f"{_num(x1)} m.",
        ],
        [
            f"  - name: poise_{k}_x",
            f"    system: {swing}_foot_x",
            f"    start: lift_off_{k}",
            f"    finish: apex_{k}",
            f"    setpoint_limits: {_box((x0, x0), zero)}",
            f"    init: {hold}",
            f"    goal: {hold}",
        ],
        [
            f"  - name: kick_{k}_x",
            f"    system: {swing}_foot_x",
            f"    start: apex_{k}",
            "    finish: kick",
            f"    setpoint_limits: {_box((x0, x1), (0.0, kick.kick_velocity_setpoint))}",
            f"    init: {hold}",
            f"    goal: {strike}",
        ],
        [
            f"  - name: follow_{k}_x",
            f"    system: {swing}_foot_x",
            "    start: kick",
            f"    finish: touchdown_{k}",
            f"    setpoint_limits: {_box((contact, x1 + kick.follow_overshoot), zero)}",
            f"    init: {strike}",
            f"    goal: {_box((x1 - tp, x1 + tp), (-tv, tv))}",
        ],
        [
            f"  - name: lift_{k}",
            f"    system: {swing}_foot_z",
            f"    start: lift_off_{k}",
            f"    finish: apex_{k}",
            f"    setpoint_limits: {z_limits}",
            f"    init: {_box((-tp / 2, tp / 2), (-tv, tv))}",
            f"    goal: {up}",
            f"    next: carry_{k}",
        ],
        [
            f"  - name: carry_{k}",
            f"    system: {swing}_foot_z",
            f"    start: apex_{k}",
            "    finish: kick",
            f"    setpoint_limits: {z_limits}",
            f"    goal: {up_hit}",
        ],
        [
            f"  - name: lower_{k}",
            f"    system: {swing}_foot_z",
            "    start: kick",
            f"    finish: touchdown_{k}",
            f"    setpoint_limits: {z_limits}",
            f"    init: {up_hit}",
            f"    goal: {_box((-tp / 2, tp / 2), (-tv - sink, tv - sink))}",
        ],
    ]
    # The kick step's comment and activities replace the walk's last swing.
    comment = next(i for i, b in enumerate(kept) if b[0].startswith(f"  # Step {k}:"))
    kept[comment] = kick_blocks[0]
    activities = [line for b in kept + kick_blocks[1:] for line in b]

    header = [
        f"# Generated by chekhov_compile.kick ({n}-step walk and a kick); do not edit, "
        "regenerate with:",
        f"#   {kick_command(gait, kick, name)}",
        f"# The walk of chekhov_compile.gait ({k} steps); its last step kicks the ball, whose",
        "# arrival the world picks (a contingent link, predicted ahead): the steps before",
        "# stretch or shrink so that the foot meets the ball.",
    ]
    out = header + [line for line in head if not line.startswith("#")]
    out = [
        f"description: Walk {n} step(s) to a rolling ball and kick it with the {swing} foot."
        if line.startswith("description: ")
        else line
        for line in out
    ]
    events_at = out.index(f"  lift_off_{k}, apex_{k}, touchdown_{k},")
    out[events_at] = f"  lift_off_{k}, apex_{k}, kick, touchdown_{k},"
    stop_at = out.index("  stop]")
    out[stop_at] = "  stop, ball_arrives]  # the world's: the ball at the kick point"
    out += activities

    dropped = {
        f"  - {{from: lift_off_{k}, to: apex_{k}, ",
        f"  - {{from: apex_{k}, to: touchdown_{k}, ",
    }
    constraints = [line for line in tail if not any(line.startswith(d) for d in dropped)]
    constraints += [
        f"  - {{from: lift_off_{k}, to: apex_{k}, min: {_num(kick.lift_min)}, "
        f"max: {_num(kick.lift_max)}}}  # the kicking foot lifted",
        f"  - {{from: apex_{k}, to: kick, min: {_num(kick.kick_min)}, "
        f"max: {_num(kick.kick_max)}}}  # the fast swing",
        f"  - {{from: kick, to: touchdown_{k}, min: {_num(kick.follow_min)}, "
        f"max: {_num(kick.follow_max)}}}  # braked and set down",
        f"  # The ball arrives {_num(lo)} to {_num(hi)} s after the start (the nominal kick "
        f"at {_num(t_nom)} s ± {_num(100 * kick.arrival_window)} %),",
        f"  # predicted {_num(kick.lead)} s ahead within ± {_num(kick.accuracy)} s.",
        f"  - {{from: start, to: ball_arrives, min: {_num(lo)}, max: {_num(hi)}, "
        f"contingent: true, observation: {{lead: {_num(kick.lead)}, "
        f"accuracy: {_num(kick.accuracy)}}}}}",
        f"  - {{from: kick, to: ball_arrives, min: {_num(-kick.kick_tolerance)}, "
        f"max: {_num(kick.kick_tolerance)}}}  # the foot meets the ball",
        # The swing starts when the ball is a swing away: then every kick time the ball
        # allows is one the swing can take (an apex timed alone may leave it none).
        f"  - {{from: apex_{k}, to: ball_arrives, min: {_num(swing_lo)}, "
        f"max: {_num(swing_hi)}}}  # the swing starts a swing before the ball",
    ]
    return "\n".join(out + constraints) + "\n"

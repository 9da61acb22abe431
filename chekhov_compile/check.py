"""``qsp-compile check``: verify a compiled plan the way CI and users do.

The checks, in order: the file loads (format, version, source sha256 — see
:func:`chekhov_run.load`); every polygon (goals, tube goals, cross sections) is convex and
counter-clockwise; every chained goal lies inside its successor's cross section for the
successor duration it serves (or inside the successor's explicit init region); every
start region lies inside the cross sections of the durations the dynamics allow; and a
soundness sample: random states inside random cross sections, forward-simulated with the
exact transition Φ(Δ), γ(Δ) and setpoints held over each control period, must end in
the tube's goal. The setpoints are the ones the dispatcher's law for the artifact's kind
would pick: for constant sections the setpoint QP of the paper's Fig. 9 (re-solved every
period); for stepwise sections the per-tick law, the admissible input interval
``{v ∈ V : Φ(Δ) x + γ(Δ) v ∈ S_{k−1}}`` and its deepest point
(:func:`chekhov_run.core.steering.deepest_input`). Stepwise sections are also cross-checked
against an independent reference: an LP over the setpoint sequences ``v_1..v_k``
(``scipy.optimize.linprog``, the exact dynamics, the goal's rows at the end) must reach
the goal from vertices pulled slightly inward and fail from vertices pushed outward.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chekhov_compile.exceptions import ArtifactCheckError
from chekhov_compile.flowtubes import polygon
from chekhov_compile.foothold_check import check_footholds, widened
from chekhov_run import load
from chekhov_run.core.geometry import halfplanes
from chekhov_run.core.setpoint import DEFAULT_SOLVER, choose_setpoint
from chekhov_run.core.siso import transition
from chekhov_run.core.steering import deepest_input
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

DEFAULT_SAMPLES = 200
CONTAINMENT_TOL = 1e-7  # relative (times 1 + the largest coordinate) slack on containment
GOAL_TOL = 1e-6  # relative slack on "ends in the goal" after simulation
QP_TOL = 1e-9  # relative slack of the setpoint QP's goal rows
STEP_TOL = 1e-9  # relative slack of the per-tick law's margin (rounding in Φ x)
LP_SECTIONS = 3  # stepwise sections per activity cross-checked by the LP
LP_VERTICES = 4  # vertices per such section
INWARD = 1e-6  # vertices pulled this share of the way to the centroid: reachable
OUTWARD = 1e-2  # pushed this share away from it: not (beyond the simplification's cut)


@dataclass
class CheckReport:
    """What ``check_artifact`` verified.

    Attributes:
        path: the artifact.
        polygons: number of polygons checked for convexity and orientation.
        chain_links: number of (tube goal, successor section) containments checked.
        init_checks: number of (start region, section) containments checked.
        joint_pairs: number of (duration, successor duration) pairs the network allows
            that were checked to be controllable together from the start region.
        samples: number of forward simulations that ended in the goal.
        lp_vertices: stepwise section vertices cross-checked by the LP over setpoint
            sequences (inside reachable, outside not).
        shifted: activities whose tubes are a stored shape moved by its shift, checked
            to be that shape's activity translated (same gains, ``yd_set`` limits and
            durations; ``y_set`` limits moved by the shift; tube goals inside its goal).
        footholds: foothold rows checked against the plan
            (:mod:`chekhov_compile.foothold_check`).
        minkowski: region tube goals checked to be their nominal goal ⊕ the region.
        landings: containments of Theorem 1 for every landing in the regions.
        failures: one line per failed check (empty when the artifact passed).
    """

    path: Path
    polygons: int = 0
    chain_links: int = 0
    init_checks: int = 0
    joint_pairs: int = 0
    samples: int = 0
    lp_vertices: int = 0
    shifted: int = 0
    footholds: int = 0
    minkowski: int = 0
    landings: int = 0
    failures: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """Return a one-line summary of the checks."""
        if self.polygons == 0:
            return f"{self.path}: ok: format, version and source hash (no activities)"
        return (
            f"{self.path}: ok: {self.polygons} polygons convex and counter-clockwise, "
            f"{self.chain_links} chained goals inside their successor's sections, "
            f"{self.init_checks} start-region containments, {self.joint_pairs} pairs of "
            f"chained durations controllable together, {self.samples} simulated "
            "states reached their goal"
            + (
                f", {self.lp_vertices} section vertices agree with an LP over setpoint sequences"
                if self.lp_vertices
                else ""
            )
            + (
                f", {self.shifted} activities exact translates of a stored tube shape"
                if self.shifted
                else ""
            )
            + (
                f", {self.footholds} foothold regions: {self.minkowski} widened goals the "
                f"exact Minkowski sum, {self.landings} containments of Theorem 1 for every "
                "landing"
                if self.footholds
                else ""
            )
        )


def _inside(vertices: np.ndarray, region: np.ndarray) -> bool:
    """Whether every vertex lies in the convex CCW ``region`` (relative tolerance)."""
    return polygon.inside(vertices, region, CONTAINMENT_TOL)


def _check_polygons(a: ActivityPlan, report: CheckReport) -> None:
    named = [("goal", a.goal)] + [(f"tube {t} goal", g) for t, g in enumerate(a.tube_goals)]
    if a.init is not None:
        named.append(("init region", a.init))
    for label, vertices in named:
        report.polygons += 1
        if len(vertices) < 3 or not polygon.is_convex(vertices) or not polygon.is_ccw(vertices):
            report.failures.append(f"activity {a.name}: {label} is not a convex CCW polygon")
    for t in range(a.n_tubes):
        for k in range(a.n_steps + 1):
            vertices = a.section(t, k)
            if len(vertices) == 0:
                continue
            report.polygons += 1
            if len(vertices) < 3 or not polygon.is_convex(vertices) or not polygon.is_ccw(vertices):
                report.failures.append(
                    f"activity {a.name}: tube {t} cross section at {a.durations[k]:g} s "
                    "is not a convex CCW polygon"
                )


def _check_links(qcp: QualitativeControlPlan, a: ActivityPlan, report: CheckReport) -> None:
    if a.successor is None:
        return
    successor = qcp.activities[a.successor]
    if len(a.serves) == 0:
        # The chain was cut: the successor's explicit init region is the hand-over.
        if successor.init is None:
            report.failures.append(
                f"activity {a.name}: serves no successor tube and {successor.name} has no "
                "init region"
            )
            return
        for t, goal in enumerate(a.tube_goals):
            report.chain_links += 1
            if not _inside(goal, successor.init):
                report.failures.append(
                    f"activity {a.name}: tube {t} goal is not inside the init region of "
                    f"{successor.name}"
                )
        return
    for t, s, j in a.serves.tolist():
        report.chain_links += 1
        if not _inside(a.tube_goals[t], successor.section(s, j)):
            report.failures.append(
                f"activity {a.name}: tube {t} goal is not inside {successor.name}'s tube "
                f"{s} cross section at {successor.durations[j]:g} s"
            )


def _relative(vertices: np.ndarray | None, shift: float) -> bytes | None:
    """Return a polygon moved by ``(−shift, 0)``, rounded, as a key (None stays None)."""
    if vertices is None:
        return None
    return np.round(vertices - np.array([shift, 0.0]), 12).tobytes()


def _link_key(qcp: QualitativeControlPlan, a: ActivityPlan) -> tuple[object, ...]:
    """What :func:`_check_links` depends on, up to a translation of both activities."""
    if a.successor is None:
        return ("link", a.name)
    s = qcp.activities[a.successor]
    return ("link", a.shape, s.shape, round(s.shift - a.shift, 12), _relative(s.init, a.shift))


def _init_key(a: ActivityPlan) -> tuple[object, ...]:
    """What :func:`_check_init` depends on, up to a translation."""
    return ("init", a.shape, _relative(a.init, a.shift), a.allowed.tobytes())


def _pairs_key(qcp: QualitativeControlPlan, a: ActivityPlan) -> tuple[object, ...]:
    """What :func:`_check_pairs` depends on, up to a translation."""
    if a.init is None or a.successor is None or len(a.serves) == 0:
        return ("pairs",)
    s = qcp.activities[a.successor]
    return (
        "pairs",
        a.shape,
        s.shape,
        _relative(a.init, a.shift),
        qcp.window(a.start, a.finish),
        qcp.window(s.start, s.finish),
        qcp.window(a.start, s.finish),
    )


def _check_translate(
    owner: ActivityPlan, a: ActivityPlan, report: CheckReport, wide: bool = False
) -> None:
    """``a``'s tubes are ``owner``'s moved by ``a.shift − owner.shift``: is ``a`` so too?

    For ``y'' = kp (y_set − y) + kd (yd_set − y')`` a move of the goal and the ``y_set``
    limits by ``(δ, 0)`` moves every cross section by ``(δ, 0)``
    (:mod:`chekhov_compile.flowtubes.section_cache`); so the gains, the ``yd_set``
    limits and the durations must be the owner's and the ``y_set`` limits the owner's
    plus ``δ``; and each tube goal must lie in ``a``'s own goal region.
    """
    report.shifted += 1
    delta = a.shift - owner.shift
    scale = 1.0 + max(abs(x) for x in (*owner.y_set_limits, *a.y_set_limits))
    moved = [abs(x - (y + delta)) for x, y in zip(a.y_set_limits, owner.y_set_limits, strict=True)]
    same = (
        a.kp == owner.kp
        and a.kd == owner.kd
        and a.yd_set_limits == owner.yd_set_limits
        and np.array_equal(a.durations, owner.durations)
        and max(moved) <= CONTAINMENT_TOL * scale
    )
    if not same:
        report.failures.append(
            f"activity {a.name}: its tubes are {owner.name}'s moved by {delta:g} m, but its "
            "gains, setpoint limits or durations are not that activity's translated"
        )
        return
    if wide:  # a goal widened by a foothold region: its nominal tubes' goals are checked
        return
    for t, goal in enumerate(a.tube_goals):
        report.chain_links += 1
        if not _inside(goal, a.goal):
            report.failures.append(f"activity {a.name}: tube {t} goal is not inside its goal")


def _check_init(qcp: QualitativeControlPlan, a: ActivityPlan, report: CheckReport) -> None:
    if a.init is None:
        return
    for k in np.flatnonzero(a.allowed):
        report.init_checks += 1
        if not any(_inside(a.init, a.section(t, int(k))) for t in range(a.n_tubes)):
            report.failures.append(
                f"activity {a.name}: its init region is not inside any cross section at "
                f"{a.durations[k]:g} s, a duration the dynamics are said to allow"
            )


def _steps_in(a: ActivityPlan, window: tuple[float, float]) -> list[int]:
    """Return the steps k (k·Δ a duration of ``a``) inside ``window`` [s] (1 µs slack)."""
    lo, hi = window
    return [k for k in range(a.n_steps + 1) if lo - 1e-6 <= a.durations[k] <= hi + 1e-6]


def _check_pairs(qcp: QualitativeControlPlan, a: ActivityPlan, report: CheckReport) -> None:
    """Every pair of durations the network allows a head and its successor is controllable.

    From the head's start region r, durations (d1, d2) work together iff some tube t has
    r ⊆ CS_t(d1) and serves the successor's duration d2 (Theorem 1 along the chain).
    """
    if a.init is None or a.successor is None or len(a.serves) == 0:
        return
    successor = qcp.activities[a.successor]
    first = _steps_in(a, qcp.window(a.start, a.finish))
    second = _steps_in(successor, qcp.window(successor.start, successor.finish))
    lo, hi = qcp.window(a.start, successor.finish)
    period = a.control_period
    usable = {t: {k for k in first if _inside(a.init, a.section(t, k))} for t in range(a.n_tubes)}
    served = {t: set(a.serves[a.serves[:, 0] == t][:, 2].tolist()) for t in range(a.n_tubes)}
    for k1 in first:
        for k2 in second:
            if not lo - 1e-6 <= (k1 + k2) * period <= hi + 1e-6:
                continue
            report.joint_pairs += 1
            if not any(k1 in usable[t] and k2 in served[t] for t in range(a.n_tubes)):
                report.failures.append(
                    f"activity {a.name}: the network allows {k1 * period:g} s followed by "
                    f"{k2 * period:g} s of {successor.name}, which is not controllable "
                    "together from its init region"
                )


def simulate_to_goal(
    a: ActivityPlan, tube: int, x0: np.ndarray, steps: int, solver: str = DEFAULT_SOLVER
) -> tuple[bool, np.ndarray, str]:
    """Drive ``x0`` for ``steps`` control periods with the setpoint QP; did it reach the goal?

    Each period the QP of :func:`chekhov_run.core.setpoint.choose_setpoint` picks constant
    setpoints for the remaining time; they are held for one period Δ and the state moves
    exactly: ``x ← Φ(Δ) x + γ(Δ) (kp·y_set + kd·yd_set)``.

    Returns:
        ``(reached, final_state, reason)``; ``reason`` says why when not reached.
    """
    goal = a.tube_goals[tube]
    normals, offsets = halfplanes(goal)
    centre = goal.mean(axis=0)
    phi, gamma = transition(a.kp, a.kd, np.array([a.control_period]))
    x = np.asarray(x0, dtype=np.float64).copy()
    scale = 1.0 + float(np.max(np.abs(goal)))
    for k in range(steps, 0, -1):
        choice = choose_setpoint(
            a.kp,
            a.kd,
            x,
            k * a.control_period,
            normals,
            offsets,
            centre,
            a.y_set_limits,
            a.yd_set_limits,
            solver=solver,
            # Rounding in Φ x grows with |x|: far-out states in wide sections need slack.
            tolerance=QP_TOL * (scale + float(np.max(np.abs(x)))),
        )
        if choice is None:
            return False, x, f"the setpoint QP found no admissible setpoint with {k} steps left"
        v = a.kp * choice.y_set + a.kd * choice.yd_set
        x = phi[0] @ x + gamma[0] * v
    reached = bool(np.all(normals @ x - offsets <= GOAL_TOL * scale))
    return reached, x, "" if reached else "the final state is outside the goal"


def simulate_stepwise(
    a: ActivityPlan, tube: int, x0: np.ndarray, steps: int
) -> tuple[bool, np.ndarray, str]:
    """Drive ``x0`` for ``steps`` ticks with the stepwise law; did it reach the goal?

    Each tick ``k`` (``k`` periods left) the input is the deepest point of the admissible
    interval ``{v ∈ V : Φ(Δ) x + γ(Δ) v ∈ S_{k−1}}`` (:func:`deepest_input`), held for one
    period: ``x ← Φ(Δ) x + γ(Δ) v``.

    Returns:
        ``(reached, final_state, reason)``; ``reason`` says why when not reached.
    """
    goal = a.tube_goals[tube]
    phi, gamma = transition(a.kp, a.kd, np.array([a.control_period]))
    x = np.asarray(x0, dtype=np.float64).copy()
    for k in range(steps, 0, -1):
        target = a.section(tube, k - 1)
        normals, offsets = halfplanes(target)
        p = phi[0] @ x
        v, depth = deepest_input(normals, offsets, p, gamma[0], a.v_limits)
        scale = 1.0 + float(np.max(np.abs(target))) + float(np.max(np.abs(p)))
        if depth < -STEP_TOL * scale:
            return (
                False,
                x,
                (
                    f"no admissible input keeps the next state in the section with {k - 1} "
                    f"steps left (best margin {depth:.3g})"
                ),
            )
        x = p + gamma[0] * v
    normals, offsets = halfplanes(goal)
    scale = 1.0 + float(np.max(np.abs(goal)))
    reached = bool(np.all(normals @ x - offsets <= GOAL_TOL * scale))
    return reached, x, "" if reached else "the final state is outside the goal"


def sequence_margin(a: ActivityPlan, goal: np.ndarray, x0: np.ndarray, steps: int) -> float:
    """Return the best margin in ``goal`` after ``steps`` ticks over input sequences (an LP).

    Variables ``v_1..v_k`` in ``[v_lo, v_hi]`` and the margin ``s``; the final state
    ``Φ(Δ)^k x0 + Σ_i Φ(Δ)^{k−i} γ(Δ) v_i`` must satisfy ``N x + s ≤ h`` (unit normals),
    ``s`` maximised: ``s ≥ 0`` iff some sequence of admissible setpoints reaches the goal.
    An independent reference for stepwise sections: no polygon is formed.
    """
    from scipy.optimize import linprog

    phi, gamma = transition(a.kp, a.kd, np.array([a.control_period]))
    columns = np.zeros((2, steps))  # final-state coefficient of each v_i
    c = np.asarray(x0, dtype=np.float64)
    g = gamma[0]
    for i in range(steps - 1, -1, -1):  # v_i acts through Φ^{k-1-i} γ
        columns[:, i] = g
        g = phi[0] @ g
    for _ in range(steps):
        c = phi[0] @ c
    normals, offsets = halfplanes(goal)
    a_ub = np.hstack([normals @ columns, np.ones((len(normals), 1))])
    cost = np.zeros(steps + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=offsets - normals @ c,
        bounds=[a.v_limits] * steps + [(None, 1.0)],
        method="highs",
    )
    return float(-res.fun) if res.status == 0 else -np.inf


def _cross_check(a: ActivityPlan, rng: np.random.Generator, report: CheckReport) -> None:
    """LP over setpoint sequences at a few vertices of a few stepwise sections."""
    candidates = [
        (t, k) for t in range(a.n_tubes) for k in range(1, a.n_steps + 1) if len(a.section(t, k))
    ]
    if not candidates:
        return
    picks = rng.choice(len(candidates), size=min(LP_SECTIONS, len(candidates)), replace=False)
    for index in picks:
        t, k = candidates[int(index)]
        section = a.section(t, k)
        centre = section.mean(axis=0)
        goal = a.tube_goals[t]
        scale = 1.0 + float(np.max(np.abs(section)))
        chosen = rng.choice(len(section), size=min(LP_VERTICES, len(section)), replace=False)
        for x in section[chosen]:
            report.lp_vertices += 1
            inside = sequence_margin(a, goal, x + INWARD * (centre - x), k)
            outside = sequence_margin(a, goal, x - OUTWARD * (centre - x), k)
            where = (
                f"activity {a.name}: tube {t} section at {a.durations[k]:g} s, vertex {x.tolist()}"
            )
            if inside < -QP_TOL * scale:
                report.failures.append(
                    f"{where}: pulled inward, no setpoint sequence reaches the goal (LP margin "
                    f"{inside:.3g})"
                )
            if outside >= 0.0:
                report.failures.append(
                    f"{where}: pushed outward, a setpoint sequence still reaches the goal (LP "
                    f"margin {outside:.3g}): the section is smaller than it should be"
                )


def _sample(
    a: ActivityPlan, rng: np.random.Generator, report: CheckReport, count: int, solver: str
) -> None:
    candidates = [
        (t, k)
        for t in range(a.n_tubes)
        for k in range(1, a.n_steps + 1)
        if len(a.section(t, k)) >= 3
    ]
    if not candidates:
        return
    for _ in range(count):
        t, k = candidates[int(rng.integers(len(candidates)))]
        section = a.section(t, k)
        weights = rng.dirichlet(np.ones(len(section)))
        x0 = weights @ section
        if a.tube_kind == "stepwise":
            reached, final, reason = simulate_stepwise(a, t, x0, k)
        else:
            reached, final, reason = simulate_to_goal(a, t, x0, k, solver)
        if reached:
            report.samples += 1
        else:
            report.failures.append(
                f"activity {a.name}: tube {t}: the state {x0.tolist()} inside the cross "
                f"section at {a.durations[k]:g} s did not reach the goal ({reason}; "
                f"ended at {final.tolist()})"
            )


def check_artifact(
    path: str | Path, samples: int = DEFAULT_SAMPLES, seed: int = 0, solver: str = DEFAULT_SOLVER
) -> CheckReport:
    """Run every check on the artifact at ``path``.

    Args:
        path: the ``.qcp.h5`` file.
        samples: number of soundness simulations, spread over the activities.
        seed: seed of the sampling.
        solver: qpsolvers backend of the setpoint QP.

    Returns:
        The report of a passing artifact.

    Raises:
        ArtifactError: the file does not load (missing, foreign, other version, damaged).
        ArtifactCheckError: some check failed; the message lists every failure.
    """
    qcp = load(path)
    report = CheckReport(path=Path(path))
    rng = np.random.default_rng(seed)
    activities = list(qcp.activities.values())
    per_activity = (
        [
            samples // len(activities) + (1 if i < samples % len(activities) else 0)
            for i in range(len(activities))
        ]
        if activities
        else []
    )
    # The checks of an activity's tubes hold for every translate of them: each is done
    # once per stored shape (and per shape pair, shift difference and window for links),
    # and every other activity of a shape is checked to be that translate.
    owners: dict[int, ActivityPlan] = {}
    done: set[tuple[object, ...]] = set()
    qcp.prepare_windows([a.start for a in activities if a.init is not None and a.successor])
    wide = widened(qcp) if activities else frozenset()
    if activities:  # first: a damaged frame column explains the failures after it
        regions = check_footholds(qcp)
        report.footholds, report.minkowski = regions.footholds, regions.minkowski
        report.landings = regions.landings
        report.failures += regions.failures
    for a, count in zip(activities, per_activity, strict=True):
        owner = owners.setdefault(a.shape, a)
        if owner is not a:
            _check_translate(owner, a, report, a.name in wide)
        else:
            _check_polygons(a, report)
            if a.tube_kind == "stepwise":
                _cross_check(a, rng, report)
        checks = [(_init_key(a), _check_init), (_pairs_key(qcp, a), _check_pairs)]
        if a.name not in wide:  # a widened goal's links: check_footholds, in the landing's frame
            checks.insert(0, (_link_key(qcp, a), _check_links))
        for key, check in checks:
            if key not in done:
                done.add(key)
                check(qcp, a, report)
        _sample(a, rng, report, count, solver)
    if report.failures:
        shown = report.failures[:20]
        more = len(report.failures) - len(shown)
        raise ArtifactCheckError(
            f"{path}: {len(report.failures)} check(s) failed:\n  "
            + "\n  ".join(shown)
            + (f"\n  ... and {more} more" if more else "")
        )
    return report

"""Measure how closely a plant follows the SISO law, channel by channel.

The harness drives channels with known setpoints and gains through the
:class:`~chekhov_run.plants.base.Plant` interface only (so it measures the ideal plant
and the biped alike) and compares, per channel:

- the measured acceleration ``y''`` (central difference of the measured ``y'``) with the
  law evaluated at the measured state, ``kp (y_set − y) + kd (yd_set − y')``;
- the measured position with the law's open-loop prediction from the initial state,
  integrated exactly with the applied (piecewise-constant) setpoints:
  ``x_{k+1} = Φ(Δ) x_k + γ(Δ) v_k``, ``v = kp·y_set + kd·yd_set``;
- the measured position with the prediction over a short horizon H from the measured
  state H earlier. For an unstable law (the inverted pendulum) the open-loop error grows
  like ``e^{ωt}`` from any tiny acceleration error; the horizon error is what a
  dispatcher re-planning every tick actually meets.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from chekhov_run.plants.base import ChannelState, Legged, Plant

if TYPE_CHECKING:
    from chekhov_run.plants.biped.plant import BipedPlant

#: A setpoint schedule: ``(t [s], state) -> (y_set [m], yd_set [m/s])``.
Schedule = Callable[[float, ChannelState], tuple[float, float]]


@dataclass(frozen=True)
class ChannelDrive:
    """How to drive one channel during a measurement.

    Attributes:
        kp: [1/s²].
        kd: [1/s].
        y_set: constant position setpoint [m], or a schedule giving both setpoints.
        yd_set: constant velocity setpoint [m/s] (ignored with a schedule).
    """

    kp: float
    kd: float
    y_set: float | Schedule
    yd_set: float = 0.0

    def setpoints(self, t: float, state: ChannelState) -> tuple[float, float]:
        """The setpoints to apply at time ``t`` [s] in ``state``."""
        if callable(self.y_set):
            return self.y_set(t, state)
        return float(self.y_set), float(self.yd_set)


@dataclass(frozen=True)
class TrackingReport:
    """How one channel followed its law.

    Attributes:
        channel: the channel name.
        rms_acc_error: RMS of measured − law acceleration [m/s²].
        rms_pos_error: RMS of measured − predicted position [m].
        max_pos_error: largest |measured − predicted position| [m].
        rms_horizon_error: RMS of measured − position predicted ``horizon`` earlier [m].
        horizon: that prediction horizon [s].
        final_error: measured − predicted position at the end [m].
        time: sample times [s], shape (n,).
        y: measured positions [m], shape (n,).
        y_pred: predicted positions [m], shape (n,).
        acc: measured accelerations [m/s²], shape (n,) (NaN at both ends).
        acc_law: law accelerations at the measured state [m/s²], shape (n,).
    """

    channel: str
    rms_acc_error: float
    rms_pos_error: float
    max_pos_error: float
    rms_horizon_error: float
    horizon: float
    final_error: float
    time: np.ndarray
    y: np.ndarray
    y_pred: np.ndarray
    acc: np.ndarray
    acc_law: np.ndarray


def transition(kp: float, kd: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization of ``y'' = −kp y − kd y' + v`` over ``dt`` [s].

    Uses Van Loan's augmented exponential, valid for any gains (also kp = 0).

    Args:
        kp: [1/s²].
        kd: [1/s].
        dt: [s].

    Returns:
        ``Φ`` shape (2, 2) and ``γ`` shape (2,) with ``x(dt) = Φ x(0) + γ v``.
    """
    aug = np.zeros((3, 3))
    aug[0, 1] = 1.0
    aug[1, 0], aug[1, 1], aug[1, 2] = -kp, -kd, 1.0
    e = scipy.linalg.expm(aug * dt)
    return e[:2, :2], e[:2, 2]


def measure_tracking(
    plant: Plant,
    drives: Mapping[str, ChannelDrive],
    duration: float,
    period: float = 0.001,
    horizon: float = 0.1,
) -> dict[str, TrackingReport]:
    """Drive channels for ``duration`` [s] and compare them with their laws.

    Args:
        plant: any plant.
        drives: the gains and setpoints per channel.
        duration: [s].
        period: sampling (and setpoint update) period [s].
        horizon: horizon of the short-range prediction error [s].

    Returns:
        One report per driven channel.
    """
    n = max(2, round(duration / period))
    names = list(drives)
    y = np.empty((len(names), n + 1))
    yd = np.empty((len(names), n + 1))
    ys = np.empty((len(names), n + 1))
    yds = np.empty((len(names), n + 1))
    times = np.empty(n + 1)
    for name in names:
        plant.set_gains(name, drives[name].kp, drives[name].kd)
    for k in range(n + 1):
        times[k] = plant.time
        for i, name in enumerate(names):
            st = plant.state(name)
            y[i, k], yd[i, k] = st.y, st.yd
            ys[i, k], yds[i, k] = drives[name].setpoints(times[k], st)
            plant.set_setpoints(name, ys[i, k], yds[i, k])
        if k < n:
            plant.advance(period)
    reports: dict[str, TrackingReport] = {}
    for i, name in enumerate(names):
        drv = drives[name]
        phi, gamma = transition(drv.kp, drv.kd, period)
        x = np.array([y[i, 0], yd[i, 0]])
        pred = np.empty(n + 1)
        pred[0] = x[0]
        for k in range(n):
            v = drv.kp * ys[i, k] + drv.kd * yds[i, k]
            x = phi @ x + gamma * v
            pred[k + 1] = x[0]
        v_all = drv.kp * ys[i] + drv.kd * yds[i]  # (n + 1,)
        h = max(1, min(n, round(horizon / period)))
        xs = np.stack((y[i, : n + 1 - h], yd[i, : n + 1 - h]), axis=1)  # starts, (n+1−h, 2)
        for j in range(h):
            xs = xs @ phi.T + np.outer(v_all[j : n + 1 - h + j], gamma)
        horizon_err = y[i, h:] - xs[:, 0]
        acc = np.full(n + 1, np.nan)
        acc[1:-1] = (yd[i, 2:] - yd[i, :-2]) / (times[2:] - times[:-2])
        law = drv.kp * (ys[i] - y[i]) + drv.kd * (yds[i] - yd[i])
        err = y[i] - pred
        acc_err = (acc - law)[1:-1]
        reports[name] = TrackingReport(
            channel=name,
            rms_acc_error=float(np.sqrt(np.mean(acc_err**2))),
            rms_pos_error=float(np.sqrt(np.mean(err**2))),
            max_pos_error=float(np.max(np.abs(err))),
            rms_horizon_error=float(np.sqrt(np.mean(horizon_err**2))),
            horizon=h * period,
            final_error=float(err[-1]),
            time=times.copy(),
            y=y[i].copy(),
            y_pred=pred,
            acc=acc,
            acc_law=law,
        )
    return reports


@dataclass(frozen=True)
class ZmpLimitReport:
    """Where the ZMP limit starts to bind a CM channel in LIPM form (``y_set`` = ZMP).

    Offsets are ``y_set − y(0)`` from a standing start, in the direction searched.

    Attributes:
        channel: ``cm_x`` or ``cm_y``.
        direction: +1 or −1.
        largest_free: the largest offset tracked without the limit binding [m].
        first_bound: the smallest offset at which the plant reported the limit [m].
        cop_at_free: measured CoP offset at ``largest_free`` (should equal it) [m].
        cop_at_bound: measured CoP offset at ``first_bound`` (stays at the edge) [m].
    """

    channel: str
    direction: int
    largest_free: float
    first_bound: float
    cop_at_free: float
    cop_at_bound: float


def measure_zmp_limit(
    make_plant: Callable[[], Legged],
    channel: str,
    direction: int,
    resolution: float = 0.002,
    max_offset: float = 0.4,
    hold: float = 0.02,
) -> ZmpLimitReport:
    """Bisect the LIPM setpoint offset at which the plant reports ``zmp_saturated``.

    Each trial starts a fresh plant at rest, sets ``kp = −g/z`` (the plant's
    ``lipm_kp()``), ``kd = 0`` and
    ``y_set = y(0) + direction·offset``, runs ``hold`` [s] and records whether the limit
    bound and the mean measured CoP.

    Args:
        make_plant: builds a fresh plant in double support at rest.
        channel: ``cm_x`` or ``cm_y``.
        direction: +1 or −1.
        resolution: bisection stops when the bracket is this narrow [m].
        max_offset: upper end of the search [m] (must bind).
        hold: duration of each trial [s].

    Returns:
        The bracket and the CoP measured at its ends.
    """
    axis = "xy".index(channel[-1])

    def trial(offset: float) -> tuple[bool, float]:
        plant = make_plant()
        kp = plant.lipm_kp()
        y0 = plant.state(channel).y
        plant.set_gains(channel, kp, 0.0)
        plant.set_setpoints(channel, y0 + direction * offset)
        bound = False
        cops = []
        for _ in range(max(1, round(hold / 0.002))):
            events = plant.advance(0.002)
            bound |= any(e.kind == "zmp_saturated" and e.subject == channel for e in events)
            cops.append(float(plant.zmp()[axis]))
        return bound, direction * (float(np.mean(cops)) - y0)

    lo, hi = 0.0, max_offset
    cop_lo, cop_hi = trial(lo)[1], trial(hi)[1]
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        bound, cop = trial(mid)
        if bound:
            hi, cop_hi = mid, cop
        else:
            lo, cop_lo = mid, cop
    return ZmpLimitReport(channel, direction, lo, hi, cop_lo, cop_hi)


@dataclass(frozen=True)
class LiftoffKick:
    """How far the CM left its law right after one lift-off.

    The error is ``e(t) = ẏ_measured(t) − ẏ_law(t)`` on ``cm_x`` and ``cm_y``, where
    ``ẏ_law`` integrates the channel's law exactly, ``x_{k+1} = Φ x_k + γ v_k`` per
    physics step with the setpoints and gains in force, from the state measured when
    the single support took effect (the plant's ``support`` switch), over ``window``.

    Attributes:
        time: when single support took effect [s].
        stance: the stance foot.
        max_error: largest ``|e|`` over the window per channel [m/s], ``{"cm_x", "cm_y"}``.
        window: [s].
    """

    time: float
    stance: str
    max_error: dict[str, float]
    window: float
    max_shortfall: dict[str, float] = field(default_factory=dict)
    zmp_limited: bool = False

    @property
    def worst(self) -> float:
        """``max_error`` over both channels [m/s]."""
        return max(self.max_error.values())


class LiftoffRecorder:
    """A plant observer recording the CM channels and their commands every physics step.

    Attach with ``plant.observers.append(recorder)`` before a run, then read
    :meth:`kicks`. It calls ``state()`` after every step (costly: a measurement each).

    Args:
        window: how long after each lift-off the law is followed [s].
    """

    CHANNELS = ("cm_x", "cm_y")

    def __init__(self, window: float = 0.05) -> None:
        self.window = window
        self.rows: list[tuple[float, str, tuple[float, ...]]] = []

    def __call__(self, plant: BipedPlant) -> None:
        """Record time, support, and per CM channel (y, ẏ, y_set, ẏ_set, kp, kd, c̈_asked)."""
        values: list[float] = []
        asked = plant.last_cm_acc
        for i, ch in enumerate(self.CHANNELS):
            s = plant.state(ch)
            c = plant.command(ch)
            values += [s.y, s.yd, c.y_set, c.yd_set, c.gains.kp, c.gains.kd, float(asked[i])]
        values.append(float(sum(plant.saturated_ticks.values())))
        self.rows.append((plant.time, str(plant.support), tuple(values)))

    def kicks(self) -> list[LiftoffKick]:
        """The error after every switch from double to single support."""
        out: list[LiftoffKick] = []
        cache: dict[tuple[float, float, float], tuple[np.ndarray, np.ndarray]] = {}
        for k in range(1, len(self.rows)):
            if not (self.rows[k - 1][1] == "double" and self.rows[k][1] != "double"):
                continue
            t0 = self.rows[k - 1][0]
            errs: dict[str, float] = {}
            short: dict[str, float] = {}
            for i, ch in enumerate(self.CHANNELS):
                n = 7 * i
                y, yd = self.rows[k - 1][2][n : n + 2]
                x = np.array([y, yd])
                v_asked = yd
                worst = worst_asked = 0.0
                j = k
                while j < len(self.rows) and self.rows[j][0] <= t0 + self.window + 1e-9:
                    t_prev, t_j = self.rows[j - 1][0], self.rows[j][0]
                    _, _, ys, yds, kp, kd, asked = self.rows[j][2][n : n + 7]
                    key = (kp, kd, round(t_j - t_prev, 9))
                    if key not in cache:
                        cache[key] = transition(kp, kd, t_j - t_prev)
                    phi, gamma = cache[key]
                    x = phi @ x + gamma * (kp * ys + kd * yds)
                    v_asked += asked * (t_j - t_prev)
                    measured = self.rows[j][2][n + 1]
                    worst = max(worst, abs(measured - float(x[1])))
                    worst_asked = max(worst_asked, abs(measured - v_asked))
                    j += 1
                errs[ch] = worst
                short[ch] = worst_asked
            limited = self.rows[j - 1][2][-1] > self.rows[k - 1][2][-1]
            out.append(LiftoffKick(t0, self.rows[k][1], errs, self.window, short, limited))
        return out

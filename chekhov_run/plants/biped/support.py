"""Support of the biped's feet: base of support, ZMP limit, swing soles, plan origin.

The support mode a plan's foot activities imply (:class:`SwingClock`, :func:`support_for`)
is any legged plant's: it lives in :mod:`chekhov_run.plants.swing`, re-exported here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from chekhov_run.core.geometry import EDGE_EPS, convex_hull, halfplanes
from chekhov_run.plants.base import EventKind, ObservedEvent, Plant
from chekhov_run.plants.swing import FOOT_PREFIXES as FOOT_PREFIXES
from chekhov_run.plants.swing import SwingClock as SwingClock
from chekhov_run.plants.swing import foot_of as foot_of
from chekhov_run.plants.swing import support_for as support_for


def shrink_polygon(vertices: npt.ArrayLike, margin: float) -> np.ndarray:
    """Move every edge of a convex counter-clockwise polygon inward by ``margin`` [m].

    Each edge ``n·p ≤ c`` (outward unit normal n) becomes ``n·p ≤ c − margin``; the new
    vertices are the intersections of consecutive shifted edges. A margin larger than
    the polygon allows collapses it to its centroid.

    Args:
        vertices: counter-clockwise convex polygon, shape (k, 2) [m], k ≥ 3.
        margin: inward offset [m], ≥ 0.

    Returns:
        The shrunk polygon, shape (k, 2).
    """
    v = np.asarray(vertices, dtype=float)
    if margin <= 0.0 or len(v) < 3:
        return v.copy()
    # Python floats: on a sole's 4–8 vertices this is 5× cheaper than the numpy calls.
    pts = v.tolist()
    k = len(pts)
    lines = []  # (n_x, n_y, c − margin) per edge, as halfplanes gives them
    for i, (x0, y0) in enumerate(pts):
        x1, y1 = pts[(i + 1) % k]
        ex, ey = x1 - x0, y1 - y0
        length = math.hypot(ex, ey)
        if length > EDGE_EPS:  # a repeated vertex carries no edge
            nx, ny = ey / length, -ex / length
            lines.append((nx, ny, nx * x0 + ny * y0 - margin))
    centroid = v.mean(axis=0)
    collapsed = np.repeat(centroid[None, :], k, axis=0)
    if len(lines) < 3:
        return collapsed
    # Vertex i lies on edges i−1 and i: Cramer's rule on each 2×2 system.
    out = []
    for (n1x, n1y, c1), (n2x, n2y, c2) in zip(lines[-1:] + lines[:-1], lines, strict=True):
        det = n1x * n2y - n1y * n2x  # > 0 for a convex CCW polygon
        if det == 0.0:
            return collapsed
        out.append(((c1 * n2y - c2 * n1y) / det, (n1x * c2 - n2x * c1) / det))
    # If the margin inverted the polygon, collapse it rather than return a flipped shape.
    for nx, ny, c in lines:
        for ox, oy in out:
            if nx * ox + ny * oy > c + 1e-9:
                return collapsed
    area2 = sum(
        xa * yb - xb * ya for (xa, ya), (xb, yb) in zip(out, out[1:] + out[:1], strict=True)
    )
    if area2 <= 0.0:
        return collapsed
    return np.array(out)


def project_to_polygon(point: npt.ArrayLike, vertices: npt.ArrayLike) -> np.ndarray:
    """Closest point of a convex counter-clockwise polygon to ``point`` [m].

    Args:
        point: shape (2,) [m].
        vertices: counter-clockwise convex polygon, shape (k, 2) [m].

    Returns:
        ``point`` itself when inside, else its projection on the boundary, shape (2,).
    """
    p = np.asarray(point, dtype=float)
    v = np.asarray(vertices, dtype=float)
    if len(v) == 0:
        return p.copy()
    if len(v) == 1:
        return v[0].copy()
    # Python floats: on a sole's 4–8 vertices this is 4× cheaper than the numpy calls.
    px, py = p.tolist()
    a = v.tolist()
    edges = [
        (ax, ay, bx - ax, by - ay) for (ax, ay), (bx, by) in zip(a, a[1:] + a[:1], strict=True)
    ]
    if len(a) >= 3 and all(ex * (py - ay) - ey * (px - ax) >= 0.0 for ax, ay, ex, ey in edges):
        return p.copy()
    best, best_d2 = (px, py), math.inf  # kept only for a NaN point, as numpy's NaN
    for ax, ay, ex, ey in edges:
        length2 = ex * ex + ey * ey
        s = ((px - ax) * ex + (py - ay) * ey) / (length2 if length2 != 0.0 else 1.0)
        s = min(max(s, 0.0), 1.0)
        cx, cy = ax + s * ex, ay + s * ey
        d2 = (cx - px) * (cx - px) + (cy - py) * (cy - py)
        if d2 < best_d2:  # the first of equal distances, as argmin
            best, best_d2 = (cx, cy), d2
    return np.array(best)


class ZmpMonitor:
    """Whether the ZMP limit binds each CM channel, tick by tick, and the events when it changes.

    It binds when the implied LIPM ZMP had to be projected into the support, or when the
    QP delivered less CM acceleration than asked (``Σf/m`` short by more than
    3 % + 0.02 [m/s²]) *and* its CoP is on the edge of what the corner forces can reach:
    the legs' own angular momentum moves the CoP ahead of the LIPM ZMP, so the physical
    edge can be reached before the LIPM test says so. A shortfall with the CoP inside
    (another task or limit wins, e.g. a leg at full reach) is counted in
    :attr:`shortfall_ticks`, not reported as a ZMP limit.

    Args:
        channels: the CM channels, in (x, y) order.
        mass: the robot's mass the QP plans with [kg].
        fz_min: least normal force per stance corner [N].

    Attributes:
        saturated_ticks: control ticks on which the ZMP limit bound, per channel.
        shortfall_ticks: control ticks on which the QP delivered less CM acceleration than
            asked with its CoP inside the support, per channel.
    """

    def __init__(self, channels: tuple[str, ...]) -> None:
        self.channels = channels
        self.saturated_ticks = dict.fromkeys(channels, 0)
        self.shortfall_ticks = dict.fromkeys(channels, 0)
        self._bound = dict.fromkeys(channels, False)
        self._hull_key: object = None
        self._hull: tuple[np.ndarray, int, np.ndarray, np.ndarray] = (
            np.zeros(2),
            0,
            np.zeros((0, 2)),
            np.zeros(0),
        )

    def update(
        self,
        now: float,
        demand: np.ndarray,
        limited: np.ndarray,
        cm_acc: np.ndarray,
        forces: np.ndarray | None,
        hull_key: object,
        corners: Callable[[], np.ndarray],
        mass: float,
        fz_min: float,
    ) -> list[ObservedEvent]:
        """Count this tick and return the ``zmp_saturated`` / ``zmp_released`` events.

        Args:
            now: the tick's time [s].
            demand: the LIPM ZMP the channels implied [m], shape (2,).
            limited: that ZMP projected into the support [m], shape (2,).
            cm_acc: the CM acceleration asked of the QP [m/s²], shape (2,).
            forces: the QP's corner forces [N], shape (n, 3), None when it failed.
            hull_key: the corners' hull is recomputed when this changes.
            corners: the stance corners' positions [m], shape (n, 2).
            mass: the mass the QP planned its forces for [kg].
            fz_min: the QP's least normal force per corner [N].
        """
        events: list[ObservedEvent] = []
        asked = cm_acc.tolist()
        short = [False, False]
        delivered = asked
        at_edge = False
        if forces is not None:
            f = forces.reshape(-1).tolist()  # a list's sums beat a numpy reduction on 8×3
            delivered = [sum(f[0::3]) / mass, sum(f[1::3]) / mass]  # [m/s²]
            short = [abs(delivered[i] - asked[i]) > 0.03 * abs(asked[i]) + 0.02 for i in (0, 1)]
            if short[0] or short[1]:
                at_edge = self._cop_at_edge(forces, hull_key, corners(), fz_min)
        lim, dem = limited.tolist(), demand.tolist()
        for i, ch in enumerate(self.channels):
            # 0.1 [mm]: below this the projection only reflects the feet's tiny tilts.
            projected = abs(lim[i] - dem[i]) > 1e-4
            if short[i] and not at_edge:
                self.shortfall_ticks[ch] += 1
            bound = projected or bool(short[i] and at_edge)
            if bound:
                self.saturated_ticks[ch] += 1
            if bound == self._bound[ch]:
                continue
            self._bound[ch] = bound
            if not bound:
                detail = f"ZMP {limited[i]:+.3f} [m] within the support again"
            elif projected:
                detail = f"ZMP demanded {demand[i]:+.3f} [m], limited to {limited[i]:+.3f} [m]"
            else:
                detail = (
                    f"CM acceleration {cm_acc[i]:+.3f} [m/s²] asked, {delivered[i]:+.3f} "
                    "delivered: the CoP is at the support edge"
                )
            kind: EventKind = "zmp_saturated" if bound else "zmp_released"
            events.append(ObservedEvent(kind, now, ch, detail))
        return events

    def _cop_at_edge(
        self,
        forces: np.ndarray,
        hull_key: object,
        pts: np.ndarray,
        fz_min: float,
        tolerance: float = 0.003,
    ) -> bool:
        """Whether the QP's CoP is within ``tolerance`` [m] of the edge it can reach.

        With ``f_z,i ≥ f_min`` on n corners carrying W in total, the reachable CoP set is
        ``(f_min/W) Σ p_i + (1 − n f_min/W) hull(p)``: the support hull scaled about
        a point, not the hull itself.
        """
        if self._hull_key != hull_key:
            self._hull_key = hull_key
            self._hull = (pts.sum(axis=0), len(pts), *halfplanes(convex_hull(pts)))
        corner_sum, n, normals, offsets = self._hull
        fz = forces[:, 2]  # (n,)
        total = float(fz.sum())
        if total <= 0.0 or len(fz) != n:
            return True
        cop = fz @ pts / total
        # Edges of c0 + s·hull: N x ≤ N c0 + s c, with c0 = (f_min/W) Σ p_i.
        c0 = (fz_min / total) * corner_sum
        scale = 1.0 - n * fz_min / total
        slack = normals @ c0 + scale * offsets - normals @ cop  # (k,) distance to each edge
        return bool(slack.min() < tolerance)


class ZmpPolygon:
    """The polygon the ZMP is limited to, cached: stance feet are still.

    The stance soles' corners' hull, shrunk by ``margin_double`` [m] in double support and
    ``margin_single`` [m] in single support (:func:`shrink_polygon`). It is looked at every
    10 control ticks, and rebuilt only when a stance corner moved by more than 10 µm
    meanwhile (or the stance changed).

    Args:
        corner_sites: the sole corner sites of each foot.
        margin_double: inward margin in double support [m].
        margin_single: inward margin in single support [m].

    Attributes:
        polygon: the polygon [m], shape (k, 2), counter-clockwise.
        lines: its edges as ``(n_x, n_y, c)`` with ``n·p ≤ c`` inside, in Python floats:
            the inside test runs every tick, and on 4–8 edges Python floats beat numpy's.
        builds: how often it was rebuilt (the ZMP monitor's hull follows the rebuilds).
    """

    def __init__(
        self,
        corner_sites: Mapping[str, Sequence[int]],
        margin_double: float,
        margin_single: float,
    ) -> None:
        self._corner_sites = corner_sites
        self._margins = (margin_double, margin_single)
        self._key: tuple[tuple[str, ...], int] | None = None
        self._pts = np.zeros((0, 2))
        self.polygon = np.zeros((0, 2))
        self.lines: list[tuple[float, float, float]] = []
        self.builds = 0

    def update(self, stance: tuple[str, ...], tick: int, site_xpos: np.ndarray) -> np.ndarray:
        """Return the polygon at control tick ``tick``, rebuilt if it is due and moved.

        Args:
            stance: the feet in stance.
            tick: the control tick count.
            site_xpos: the sites' world positions [m], shape (n_sites, 3).
        """
        key = (stance, tick // 10)
        if self._key != key:
            same = self._key is not None and self._key[0] == stance
            sites = [s for f in stance for s in self._corner_sites[f]]
            pts = site_xpos[sites, :2]  # (n, 2)
            self._key = key
            if not (same and np.abs(pts - self._pts).max() <= 1e-5):
                self._pts = pts.copy()
                margin = self._margins[0] if len(stance) == 2 else self._margins[1]
                self.polygon = shrink_polygon(convex_hull(pts), margin)
                self.builds += 1
                normals, offsets = halfplanes(self.polygon)
                self.lines = [
                    (nx, ny, c)
                    for (nx, ny), c in zip(normals.tolist(), offsets.tolist(), strict=True)
                ]
        return self.polygon


def swing_sole_acceleration(
    law: np.ndarray,
    sole_vel: np.ndarray,
    *,
    landing: bool,
    early: bool,
    touching: bool,
    since: float,
    damping: float,
    press: float,
    early_press: float,
    ramp: float,
) -> np.ndarray:
    """The acceleration a swing sole is asked for [m/s²], shape (3,).

    - Landing (double support commanded, a corner touches, not confirmed yet): the
      channels (which may still push the sole into the ground and bounce it) are left:
      ``a = −damping · v − press · e_z``, until the corners settle.
    - Touched before the plan's touchdown (``early``: the sole has been off the floor
      since its lift-off): the forward channels still drive it to its goal, its height
      channel rests, ``a_z = −damping · v_z − early_press``; dragged forward on the floor
      by its channels alone it hopped (2–3 touchdowns per landing).
    - Otherwise the laws, with the horizontal part scaled by ``since / ramp`` for
      ``ramp`` [s] after the support switch: a PD step asks ``kp·Δx`` of the sole at once,
      whose reaction the stance sole's CoP cannot balance (docs/walking.md).

    Args:
        law: the foot channels' laws [m/s²], shape (3,).
        sole_vel: the sole's velocity [m/s], shape (3,).
        landing: double support is commanded.
        early: the sole has been airborne since its swing began.
        touching: a corner of the sole touches the floor.
        since: time since single support took effect [s].
        damping: [1/s].
        press: [m/s²].
        early_press: [m/s²].
        ramp: [s], 0 for none.
    """
    if landing and touching:
        acc = -damping * sole_vel
        acc[2] -= press
        return acc
    acc = law.copy()
    if early and touching:
        acc[2] = -damping * sole_vel[2] - early_press
    elif ramp > 0.0 and since < ramp:
        acc[:2] *= since / ramp
    return acc


LANDING_DEPTH = 0.004  # [m] foot z origin below the standing sole: see biped_origin


def biped_origin(plant: Plant, landing_depth: float = LANDING_DEPTH) -> dict[str, float]:
    """Return the plan origin of every biped channel in the world frame [m].

    ``cm_x``/``cm_y``: the midpoint of the two soles; ``<foot>_foot_<axis>``: that sole's
    own position, so that a plan sees 0 for a foot where it stands; except the lateral
    ``<foot>_foot_y``, measured from the midpoint of the soles as the CM is (the gait's
    lateral swings of foothold regions, ``qsp-compile gait --foothold-region``, write
    the footprints ``±step_width / 2`` there; a plan without them never drives it), and the height
    ``<foot>_foot_z``, measured from ``landing_depth`` below the standing sole. A plan's
    touchdown region (±5 mm about 0 in the walks) then means "within 1 mm of the floor or
    pressed into it": a PD descent aiming at the region's centre pushes the sole onto the
    floor instead of hovering 4 mm above it, where the region is met but no weight is
    carried.
    """
    origin = {}
    for channel in plant.channels:
        if channel.startswith("cm_") or channel.endswith("_foot_y"):
            axis = channel[-1]
            left = plant.state(f"left_foot_{axis}").y
            right = plant.state(f"right_foot_{axis}").y
            origin[channel] = 0.5 * (left + right)
        else:
            depth = landing_depth if channel.endswith("_z") else 0.0
            origin[channel] = plant.state(channel).y - depth
    return origin

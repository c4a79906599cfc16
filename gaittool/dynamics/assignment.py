"""Foot assignment of force-plate loads: which foot stands on a plate, frame by frame.

Array convention: axis 0 is the marker frame T, then the plate P (or the foot's points K), then
the components; SI units (m, m/s, N); canonical lab frame (Z up, X forward, Y left). Foot points
are (T, K, 3) per side, the heel first, then forefoot points (HEE, MT2, MT5), NaN where missing.

A plate's load belongs to the foot that stands on it, alone, and whose outline holds the COP:

* a foot *stands on* plate p in frame t when it is planted -- its lowest point within 6 cm of
  the plate surface and its slowest point moving at less than 0.5 m/s horizontally over the ground
  (a swing foot moves at 1-5 m/s, 2x the walking speed in mid-swing; a stance foot's heel or toe
  pivot is still, < 0.15 m/s in the Qualisys walks) -- and a marker of it
  lies more than 2 cm inside the plate's outline (on a treadmill belt: all its markers inside);
* its *outline* is the convex hull of its markers and of toe tips estimated 35 % of the
  heel-to-forefoot distance ahead of the forefoot markers;
* frames where both feet stand on the plate, widened by 20 ms either side (the 6 Hz filter spreads
  each foot's load), are *shared*: the load is given to neither foot and both are flagged "two feet
  on plate"; a plate load while no foot stands on it is given to none and flagged for both feet.

NaN policy: missing foot points count as "not there" (a foot without points in a frame does not
stand anywhere); a contact whose feet have no points at all is unassigned and flagged.
"""
from __future__ import annotations

import warnings

import numpy as np

from gaittool.io.trial import ForcePlate
from gaittool.runs import true_runs

SIDES = ("R", "L")
"""Foot codes in ``GroundReactions.foot_assignment``: 0 right, 1 left (-1 none)."""

COP_MARGIN = 0.08          # m: COP farther than this from the foot's outline -> not explained by the foot
EDGE_MARGIN = 0.02         # m: a marker this far inside a plate's outline stands on it; this far beyond -> off the edge
PLANTED_HEIGHT = 0.06      # m: a foot whose lowest point is this close to the surface may stand on it
PLANTED_SPEED = 0.5        # m/s: ... and whose slowest point moves slower than this over the ground
TILTED_HEIGHT = 0.10       # m: lowest point of a foot landing or pushing off (inclined) at most this high
MIN_FRAMES = 3             # frames a condition must hold (a foot on a plate, a COP outside, a foot off the edge)
TOE_EXTENSION = 0.35       # toes: forefoot points pushed forward by this fraction of heel -> forefoot
CORE_FRACTION = 0.2        # COP checks use the frames loaded above this fraction of the plate's peak
SHARED_PAD_S = 0.02        # s: shared frames widened by this either side (the filter spreads each foot's load)

_SHARED, _NOBODY = 2, 3    # frame labels besides the side codes 0 (R) and 1 (L)


def assign_feet(plates, cop: np.ndarray, normal_force: np.ndarray, geometry, foot_points, *, rate: float,
                threshold_n: float = 20.0, belt_sides=None) -> tuple[np.ndarray, list]:
    """Foot of every loaded plate frame, and the loads that must not be used for kinetics.

    Parameters
    ----------
    plates : sequence of ForcePlate (P)
        For the outlines (``corners``; type-0 plates have none that belong to the lab).
    cop : (T, P, 3) float64, m
        Filtered COP, NaN where the plate is not loaded.
    normal_force : (T, P) float64, N
        Filtered normal force.
    geometry : sequence of (centre (3,), normal (3,)) per plate
    foot_points : dict side -> (T, K, 3) float64 or None
        Heel first, then forefoot points.
    rate : float, Hz
    threshold_n : float, N
    belt_sides : sequence of "R"/"L"/None per plate, optional
        Treadmill: every load of a belt goes to its side; with ``foot_points``, frames in which the
        other foot also stands on the belt (crossing over) are shared.

    Returns
    -------
    assignment : (T, P) int8
        0 right, 1 left, -1 none (not loaded, shared, or explained by no foot).
    invalid : list of (plate, side, first_frame, last_frame, reason)
        Frames inclusive; side "" = both feet. Reasons: "two feet on plate", "no foot on the plate",
        "COP outside the foot", "foot off plate edge", "no foot markers to assign the contact".
    """
    T, P = normal_force.shape
    pts = {s: _as_points(foot_points.get(s), T) for s in SIDES} if foot_points else {}
    pts = {s: v for s, v in pts.items() if v is not None and np.isfinite(v).any()}
    outline_pts = {s: _with_toes(v)[:, :, :2] for s, v in pts.items()}
    slow = {s: slowest_point_speed(v, rate) < PLANTED_SPEED for s, v in pts.items()}
    assignment = np.full((T, P), -1, dtype=np.int8)
    invalid: list[tuple[int, str, int, int, str]] = []
    for p, plate in enumerate(plates):
        loaded = np.isfinite(cop[:, p]).all(axis=1)
        if not loaded.any():
            continue
        centre, normal = geometry[p]
        poly = _outline(plate) if plate.type != 0 else None
        belt = None if belt_sides is None else belt_sides[p]
        dist = {s: _hull_distance(cop[:, p, :2], v) for s, v in outline_pts.items()}
        on = {s: _stands_on(pts[s], slow[s], poly, centre, normal, all_inside=belt is not None)
              for s in pts}
        if poly is None:          # no outline: a planted foot stands on the plate where its outline holds the COP
            on = {s: m & (np.nan_to_num(dist[s], nan=np.inf) <= COP_MARGIN) for s, m in on.items()}
        core_n = max(threshold_n, CORE_FRACTION * float(np.max(normal_force[:, p], initial=0.0)))
        for a, b in true_runs(loaded):
            if not pts and belt is None:
                invalid.append((p, "", a, b - 1, "no foot markers to assign the contact"))
                continue
            if belt is None and not any(np.isfinite(v[a:b]).any() for v in pts.values()):
                invalid.append((p, "", a, b - 1, "no foot markers to assign the contact"))
                continue
            label = _frame_labels(a, b, on, belt)
            label = _pad_shared(label, int(np.ceil(SHARED_PAD_S * rate)))
            if label[0] == _NOBODY:      # e.g. a foot still landing when the trial ends: the low foot holding the COP
                label[:] = _low_foot_holding_cop(a, b, pts, dist, centre, normal, label[0])
            for lab, f0, f1 in _label_runs(label, a):
                if lab == _SHARED:
                    invalid += [(p, s, f0, f1, "two feet on plate") for s in SIDES]
                    continue
                if lab == _NOBODY:
                    invalid.append((p, "", f0, f1, "no foot on the plate"))
                    continue
                side = SIDES[lab]
                assignment[f0:f1 + 1, p] = lab
                if side not in pts:
                    continue
                core = normal_force[f0:f1 + 1, p] >= core_n
                d = dist[side][f0:f1 + 1][core]
                if int(np.sum(np.isfinite(d) & (d > COP_MARGIN))) >= MIN_FRAMES:
                    invalid.append((p, side, f0, f1, "COP outside the foot"))
                elif poly is not None and belt is None:
                    own = pts[side][f0:f1 + 1][on[side][f0:f1 + 1] & core]
                    out = _outside_distance(poly, own[:, :, :2])
                    beyond = np.where(np.isfinite(out), out, -np.inf).max(axis=1) > EDGE_MARGIN
                    if int(beyond.sum()) >= MIN_FRAMES:
                        invalid.append((p, side, f0, f1, "foot off plate edge"))
    return assignment, invalid


def _frame_labels(a: int, b: int, on: dict, belt: str | None) -> np.ndarray:
    """(b - a,) labels of one contact's frames: 0 R, 1 L, _SHARED, _NOBODY.

    Frames where no foot is seen on the plate take the label of the nearest frame that has one (the
    filtered load spreads a few frames beyond the foot's contact); a contact where no foot is ever
    seen is _NOBODY (with a belt side: that side)."""
    n = b - a
    r = on["R"][a:b] if "R" in on else np.zeros(n, bool)
    l = on["L"][a:b] if "L" in on else np.zeros(n, bool)
    if belt is not None:
        own, other = (r, l) if belt == "R" else (l, r)
        label = np.where(own & other, _SHARED, SIDES.index(belt))
        return label.astype(np.int8)
    label = np.full(n, -1, dtype=np.int8)
    label[r & ~l] = 0
    label[l & ~r] = 1
    label[r & l] = _SHARED
    seen = np.flatnonzero(label >= 0)
    if seen.size == 0:
        return np.full(n, _NOBODY, dtype=np.int8)
    nearest = seen[np.clip(np.searchsorted(seen, np.arange(n)), 0, seen.size - 1)]
    before = seen[np.clip(np.searchsorted(seen, np.arange(n)) - 1, 0, seen.size - 1)]
    pick = np.where(np.abs(before - np.arange(n)) <= np.abs(nearest - np.arange(n)), before, nearest)
    return label[pick]


def _low_foot_holding_cop(a, b, pts, dist, centre, normal, default):
    """The code of the only foot that is low (lowest point within TILTED_HEIGHT of the surface: a
    contact too short or too close to the trial's ends to see the foot planted is a landing or a
    push-off) and whose outline holds the COP (median distance <= COP_MARGIN) over frames [a, b),
    else ``default``."""
    found = []
    for s, v in pts.items():
        seg = v[a:b]
        ok = np.isfinite(seg).all(axis=2)
        height = np.where(ok, (seg - centre) @ normal, np.inf).min(axis=1)
        d = dist[s][a:b]
        if np.any(height < TILTED_HEIGHT) and np.isfinite(d).any() and np.nanmedian(d) <= COP_MARGIN:
            found.append(SIDES.index(s))
    return found[0] if len(found) == 1 else default


def _pad_shared(label: np.ndarray, k: int) -> np.ndarray:
    """Widen every run of _SHARED frames by k frames either side (within the contact)."""
    shared = label == _SHARED
    if k <= 0 or not shared.any():
        return label
    wide = np.convolve(shared.astype(float), np.ones(2 * k + 1), mode="same") > 0.5
    return np.where(wide & (label != _NOBODY), _SHARED, label).astype(np.int8)


def _label_runs(label: np.ndarray, offset: int) -> list[tuple[int, int, int]]:
    """(label, first_frame, last_frame) runs of constant label, frames inclusive, shifted by ``offset``."""
    cut = np.flatnonzero(np.diff(label)) + 1
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut, [len(label)])) - 1
    return [(int(label[s]), int(s + offset), int(e + offset)) for s, e in zip(starts, ends)]


def _stands_on(pts: np.ndarray, slow: np.ndarray, poly, centre, normal, *, all_inside: bool) -> np.ndarray:
    """(T,) bool: the foot is planted (low and slow) with a marker inside the plate's outline (runs and
    holes shorter than MIN_FRAMES removed)."""
    ok = np.isfinite(pts).all(axis=2)
    height = np.where(ok, (pts - centre) @ normal, np.inf).min(axis=1)
    on = slow & (height < PLANTED_HEIGHT) & ok.any(axis=1)
    if poly is not None:
        depth = -_outside_distance(poly, pts[:, :, :2])
        if all_inside:
            inside = np.where(ok, depth >= 0.0, True).all(axis=1)
        else:
            inside = np.where(ok, depth > EDGE_MARGIN, False).any(axis=1)
        on &= inside
    return _clean_mask(on, MIN_FRAMES)


def slowest_point_speed(pts: np.ndarray, rate: float, *, vertical: bool = False) -> np.ndarray:
    """(T,) m/s: the smallest horizontal speed over the foot's points, relative to the ground under it.

    The ground velocity is the median horizontal velocity of the lowest point in the foot's lowest
    quarter of frames (0 overground, the belt's on a treadmill); NaN frames give +inf. With
    ``vertical`` the points' vertical speed counts too (|v - u| in 3-D): a foot still descending
    onto a floor of unknown height is not yet standing."""
    if len(pts) < 3:
        return np.zeros(len(pts))
    v = np.gradient(pts[:, :, :3 if vertical else 2], 1.0 / rate, axis=0)
    z = pts[:, :, 2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # frames without points give NaN
        zmin = np.nanmin(z, axis=1)
        low = np.isfinite(zmin) & (zmin <= np.nanpercentile(zmin, 25)) if np.isfinite(zmin).any() else zmin > 0
        lowest = np.nanargmin(np.where(np.isfinite(z), z, np.inf), axis=1)
        v_low = v[np.arange(len(v)), lowest]
        good = low & np.isfinite(v_low).all(axis=1)
        ground = np.median(v_low[good], axis=0) if good.any() else np.zeros(v.shape[2])
    if vertical:
        ground[2] = 0.0
    speed = np.linalg.norm(v - ground, axis=2)
    return np.where(np.isfinite(speed), speed, np.inf).min(axis=1)


def _as_points(fp, T: int) -> np.ndarray | None:
    if fp is None:
        return None
    fp = np.asarray(fp, dtype=float)
    return fp[:, None, :] if fp.ndim == 2 else fp


def _with_toes(pts: np.ndarray) -> np.ndarray:
    """(n, K + K-1, 3): the foot's points (heel first) plus estimated toe tips.

    The COP reaches the toes at push-off, ahead of the forefoot markers: each forefoot point m
    adds m + 0.35 (m - heel) (heel-to-MT-head ~0.18 m, toes ~0.07 m further; foot proportions).
    """
    if pts.shape[1] < 2:
        return pts
    heel = pts[:, :1]
    toes = pts[:, 1:] + TOE_EXTENSION * (pts[:, 1:] - heel)
    return np.concatenate([pts, toes], axis=1)


# ------------------------------------------------------------------------------ geometry helpers
def _clean_mask(mask: np.ndarray, min_len: int) -> np.ndarray:
    """Close holes shorter than min_len, then drop runs shorter than min_len."""
    out = np.asarray(mask, bool).copy()
    if min_len <= 1:
        return out
    for a, b in true_runs(~out):
        if a > 0 and b < len(out) and b - a < min_len:
            out[a:b] = True
    for a, b in true_runs(out):
        if b - a < min_len:
            out[a:b] = False
    return out


def _outline(plate: ForcePlate):
    """(4, 2) horizontal corners ordered counter-clockwise, or None where they span no area (all-zero
    or .mot corners)."""
    c = np.asarray(plate.corners, dtype=float)[:, :2]
    if abs(_cross2(c[0] - c[1], c[0] - c[3])) < 1e-8:
        return None
    centre = c.mean(axis=0)
    ang = np.arctan2(c[:, 1] - centre[1], c[:, 0] - centre[0])
    return c[np.argsort(ang)]


def _outside_distance(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Signed distance (> 0 outside) of horizontal points (..., 2) from a convex CCW polygon
    (the largest outward distance to an edge line: exact inside and along the edges)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    nrm = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]   # outward for CCW
    return np.max(((pts[..., None, :] - a) * nrm).sum(axis=-1), axis=-1)


def _hull_distance(q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(n,) horizontal distance of points q (n, 2) to the convex hull of pts (n, K, 2) per frame,
    0 inside; NaN points are ignored; NaN where a frame has no points or q is NaN."""
    n, K, _ = pts.shape
    ok = np.isfinite(pts).all(axis=2)
    d = np.full(n, np.inf)
    # distance to every segment (and vertex) between pairs of points
    for i in range(K):
        for j in range(i, K):
            a, b = pts[:, i], pts[:, j]
            ab = b - a
            L2 = (ab * ab).sum(axis=1)
            t = np.clip(((q - a) * ab).sum(axis=1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
            dist = np.linalg.norm(q - (a + t[:, None] * ab), axis=1)
            good = ok[:, i] & ok[:, j]
            d = np.where(good, np.minimum(d, dist), d)
    # inside any triangle of three points -> inside the hull
    for i in range(K):
        for j in range(i + 1, K):
            for k in range(j + 1, K):
                a, b, c = pts[:, i], pts[:, j], pts[:, k]
                good = ok[:, i] & ok[:, j] & ok[:, k]
                s1 = _cross2(b - a, q - a)
                s2 = _cross2(c - b, q - b)
                s3 = _cross2(a - c, q - c)
                inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
                d = np.where(good & inside, 0.0, d)
    d = np.where(np.isfinite(q).all(axis=1), d, np.inf)
    return np.where(np.isinf(d), np.nan, d)


def _cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

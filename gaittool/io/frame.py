"""Canonical lab frame: detect a file's vertical axis and direction of progression.

gaittool's canonical frame (DESIGN.md §3): Z up (gravity -Z), X the direction
of progression, Y to the left (Y = Z × X, a proper rotation, det = +1).
Readers call :func:`canonical_frame` on the markers in the file's own frame
(metres, HBM names after label mapping) and rotate markers, plate corners and
type-0 lab forces with the returned rotation, ``x_canon = R @ x_file``.

Vertical axis, first that applies:

1. the override (session.toml ``[frame] vertical = "y"``, ``"-z"``...);
2. the static pose: the median over frames of (mean of pelvis/trunk markers −
   mean of foot markers) is ≈0.9 m along the vertical; its largest component
   names the axis and its sign the direction (works for static and walking trials);
3. the force-plate normals: in the C3D corner order the plate z axis,
   ``(c1 − c2) × (c1 − c4)``, points down into the plate, so up = −normal;
4. the C3D ``POINT:Y_SCREEN`` hint (the lab axis drawn upwards on screen);
5. +Z.

Direction of progression (X), first that applies:

1. the override (``forward = "-x"``);
2. overground: the horizontal displacement of the pelvis centre (mean of the
   ASIS/PSIS markers) from the first to the last valid frame, if > 0.5 m;
3. treadmill or static: the direction the subject faces, mid-ASIS − mid-PSIS
   (horizontal, median over frames), else heel → forefoot;
4. the first horizontal file axis.

A detected forward direction within 25° of a file axis is snapped to it, so that
a static trial and the walking trials of a session (each trial with its own
direction of progression, e.g. walking back and forth) share clean frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaittool.errors import InputError

UPPER_MARKERS = ("LASIS", "RASIS", "LPSIS", "RPSIS", "C7", "T10", "JN", "XIPH", "LSHO", "RSHO", "LGTRO", "RGTRO")
"""Markers far above the feet in any upright pose."""
FOOT_MARKERS = ("LHEE", "RHEE", "LMT2", "RMT2", "LMT5", "RMT5", "LLM", "RLM", "LMM", "RMM")
"""Markers on or near the feet."""

OVERGROUND_DISPLACEMENT = 0.5
"""Horizontal pelvis displacement (m) above which a trial counts as overground."""
SNAP_ANGLE_DEG = 25.0
"""A detected forward direction this close (deg) to a file axis is snapped onto it."""

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class FrameInfo:
    """The file -> canonical rotation and how it was found.

    Attributes
    ----------
    rotation : (3, 3) float64
        ``x_canon = rotation @ x_file``; rows are the canonical X, Y, Z axes in file coordinates.
    vertical : str
        The file's up axis as a signed axis name (``"+y"``) or a vector string.
    forward : str
        The file direction that became canonical X (``"-x"`` or a vector string).
    vertical_method, forward_method : str
        ``"override"``, ``"markers"``, ``"plates"``, ``"screen"``, ``"default"``;
        ``"override"``, ``"pelvis displacement"``, ``"pelvis facing"``, ``"foot facing"``, ``"default"``.
    """

    rotation: np.ndarray
    vertical: str
    forward: str
    vertical_method: str
    forward_method: str


def parse_axis(spec: str, *, source: str | None = None) -> np.ndarray:
    """Unit vector of a signed axis name: ``"y"``, ``"+Y"``, ``"-x"`` -> (3,) float64."""
    s = str(spec).strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-").strip()
    if s not in _AXES:
        raise InputError(source, f"has the axis {spec!r}, which is not one of x, y, z, -x, -y, -z",
                         "write the axis as for example \"y\" or \"-x\"")
    v = np.zeros(3)
    v[_AXES[s]] = sign
    return v


def axis_name(v: np.ndarray) -> str:
    """``"+y"``-style name of a unit vector along a file axis, else its rounded components."""
    v = np.asarray(v, dtype=float)
    i = int(np.argmax(np.abs(v)))
    if abs(abs(v[i]) - 1.0) < 1e-9:
        return ("+" if v[i] > 0 else "-") + "xyz"[i]
    return "[" + ", ".join(f"{c:.3f}" for c in v) + "]"


def _stack(markers: dict, names) -> np.ndarray | None:
    arrs = [markers[n] for n in names if n in markers]
    if not arrs:
        return None
    return np.stack(arrs, axis=1)  # (T, k, 3)


def _nanmean_frames(x: np.ndarray) -> np.ndarray:
    """(T, k, 3) -> (T, 3) mean over the valid markers of each frame (NaN where none)."""
    valid = np.isfinite(x).all(axis=2)
    n = valid.sum(axis=1)
    s = np.where(valid[..., None], x, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = s / n[:, None]
    out[n == 0] = np.nan
    return out


def _vertical_from_markers(markers: dict) -> np.ndarray | None:
    up = _stack(markers, UPPER_MARKERS)
    low = _stack(markers, FOOT_MARKERS)
    if up is None or low is None:
        return None
    d = _nanmean_frames(up) - _nanmean_frames(low)
    d = d[np.isfinite(d).all(axis=1)]
    if len(d) == 0:
        return None
    med = np.median(d, axis=0)
    i = int(np.argmax(np.abs(med)))
    if abs(med[i]) < 0.3 or abs(med[i]) < 0.7 * np.linalg.norm(med):
        return None
    v = np.zeros(3)
    v[i] = np.sign(med[i])
    return v


def _vertical_from_plates(corners_list) -> np.ndarray | None:
    votes = np.zeros(3)
    for c in corners_list:
        c = np.asarray(c, dtype=float)
        n = np.cross(c[0] - c[1], c[0] - c[3])
        norm = np.linalg.norm(n)
        if not np.isfinite(norm) or norm < 1e-6:
            continue
        votes += -n / norm
    if np.linalg.norm(votes) < 1e-9:
        return None
    i = int(np.argmax(np.abs(votes)))
    v = np.zeros(3)
    v[i] = np.sign(votes[i])
    return v


def _horizontal(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    return v - np.dot(v, up) * up


def _snap(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    v = v / np.linalg.norm(v)
    best, best_cos = None, -1.0
    for i in range(3):
        if abs(up[i]) > 0.5:
            continue
        for s in (1.0, -1.0):
            e = np.zeros(3)
            e[i] = s
            c = float(np.dot(v, e))
            if c > best_cos:
                best, best_cos = e, c
    if best is not None and best_cos >= np.cos(np.radians(SNAP_ANGLE_DEG)):
        return best
    return v


def _forward_from_markers(markers: dict, up: np.ndarray) -> tuple[np.ndarray | None, str]:
    pelvis = _stack(markers, ("LASIS", "RASIS", "LPSIS", "RPSIS"))
    if pelvis is not None:
        centre = _nanmean_frames(pelvis)
        ok = np.isfinite(centre).all(axis=1)
        if ok.sum() >= 2:
            idx = np.flatnonzero(ok)
            disp = _horizontal(centre[idx[-1]] - centre[idx[0]], up)
            if np.linalg.norm(disp) > OVERGROUND_DISPLACEMENT:
                return disp, "pelvis displacement"
    asis = _stack(markers, ("LASIS", "RASIS"))
    psis = _stack(markers, ("LPSIS", "RPSIS"))
    if asis is not None and psis is not None:
        d = _nanmean_frames(asis) - _nanmean_frames(psis)
        d = d[np.isfinite(d).all(axis=1)]
        if len(d):
            h = _horizontal(np.median(d, axis=0), up)
            if np.linalg.norm(h) > 0.02:
                return h, "pelvis facing"
    heel = _stack(markers, ("LHEE", "RHEE"))
    fore = _stack(markers, ("LMT2", "RMT2", "LMT5", "RMT5"))
    if heel is not None and fore is not None:
        d = _nanmean_frames(fore) - _nanmean_frames(heel)
        d = d[np.isfinite(d).all(axis=1)]
        if len(d):
            h = _horizontal(np.median(d, axis=0), up)
            if np.linalg.norm(h) > 0.02:
                return h, "foot facing"
    return None, "default"


def rotation_from_axes(up: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """Rotation whose rows are canonical X = forward, Y = Z × X, Z = up (all in file coordinates).

    ``forward`` is made orthogonal to ``up`` first (Gram-Schmidt); det = +1 by construction.
    """
    ez = np.asarray(up, dtype=float) / np.linalg.norm(up)
    ex = _horizontal(np.asarray(forward, dtype=float), ez)
    ex = ex / np.linalg.norm(ex)
    ey = np.cross(ez, ex)
    return np.stack([ex, ey, ez])


def canonical_frame(
    markers: dict[str, np.ndarray],
    *,
    vertical: str | None = None,
    forward: str | None = None,
    plate_corners=(),
    screen_up: str | None = None,
    source: str | None = None,
) -> FrameInfo:
    """Find the rotation from a file's lab frame to the canonical frame (Z up, X forward, Y left).

    Parameters
    ----------
    markers : dict[str, (T, 3) float64], m
        Trajectories in the file frame, keyed by HBM name where mapped.
    vertical, forward : str, optional
        Overrides: signed file axes (``"y"``, ``"-x"``).
    plate_corners : sequence of (4, 3) arrays, m
        Force-plate corners in the file frame, C3D order.
    screen_up : str, optional
        C3D ``POINT:Y_SCREEN`` (``"+Z"``), used when nothing else decides.
    source : str, optional
        File name for error messages.

    Returns
    -------
    FrameInfo
    """
    if vertical is not None:
        up, vmethod = parse_axis(vertical, source=source), "override"
    else:
        up, vmethod = _vertical_from_markers(markers), "markers"
        if up is None:
            up, vmethod = _vertical_from_plates(plate_corners), "plates"
        if up is None and screen_up:
            try:
                up, vmethod = parse_axis(screen_up), "screen"
            except InputError:
                up = None
        if up is None:
            up, vmethod = np.array([0.0, 0.0, 1.0]), "default"
    if forward is not None:
        fwd, fmethod = parse_axis(forward, source=source), "override"
        if abs(np.dot(fwd, up)) > 1e-9:
            raise InputError(source, f"has the forward axis {forward!r} along the vertical axis {axis_name(up)}",
                             "set [frame] forward to a horizontal axis")
    else:
        fwd, fmethod = _forward_from_markers(markers, up)
        if fwd is None:
            i = next(i for i in range(3) if abs(up[i]) < 0.5)
            fwd = np.zeros(3)
            fwd[i] = 1.0
            fmethod = "default"
        else:
            fwd = _snap(fwd, up)
    R = rotation_from_axes(up, fwd)
    return FrameInfo(rotation=R, vertical=axis_name(up), forward=axis_name(R[0]),
                     vertical_method=vmethod, forward_method=fmethod)


def rotate(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Apply ``x_canon = R @ x_file`` to (..., 3) points or vectors (NaN stays NaN)."""
    return np.asarray(x, dtype=float) @ np.asarray(R).T

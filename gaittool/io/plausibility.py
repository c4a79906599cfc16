"""Physical plausibility of what a reader produced: marker labels, length units, force scale.

A wrong unit or a renamed marker does not make a file unreadable; it makes every
result wrong by a factor (issue 16: ``POINT:UNITS m`` over millimetres gave a
marker RMS of 521 km). These checks compare the data with the size and weight
of a person and refuse with a sentence naming the file and the likely cause:

* labels: two markers with one name in the file are refused; two labels that the
  alias tables (or the user's map) send onto one HBM-Gait name with the same
  priority are a :class:`~gaittool.errors.GaitWarning` naming both (a lower-priority
  alias, such as a toe marker standing in for MT2, is the tables' designed fallback);
* length: the median over frames of the marker cloud's extent (largest
  coordinate range among the finite markers of a frame) is about 1 m for a
  walking person (pelvis to feet, one stride long) and 1.8 m at most for a full
  marker set; outside 0.15-4 m the unit is wrong. The factor to the nearest
  plausible size, a power of ten, names the likely unit;
* coordinates beyond 100 m are a corrupt file (no gait lab is that large);
* force: over the loaded samples (vertical force > 20 N) of each plate, the mean
  vertical force of a stance is about body weight (0.8-1.2 mg in walking,
  Winter 2009, *Biomechanics and Motor Control of Human Movement*, §5.1.1);
  a plate mean above 5 mg, or any vertical force above 20 kN (the weight of two
  tonnes; the largest running loads are about 3 mg), is a scale error.
"""
from __future__ import annotations

import warnings
from collections import Counter
from typing import Iterable, Mapping

import numpy as np

from gaittool.errors import GaitWarning, InputError

BODY_EXTENT_M = (0.15, 4.0)
"""Plausible range (m) of the median per-frame extent of a person's marker cloud."""
MAX_COORDINATE_M = 100.0
"""Largest plausible marker coordinate (m) in a lab frame."""
MAX_VERTICAL_FORCE_N = 20_000.0
"""Largest plausible vertical ground reaction (N) on any plate sample."""
MAX_STANCE_BODY_WEIGHTS = 5.0
"""Largest plausible mean vertical plate force over loaded samples, in body weights."""
_LOADED_N = 20.0
_G = 9.81
_LENGTH_UNITS = {1e-3: "mm", 1e-2: "cm", 1.0: "m"}


def check_unique_labels(labels: Iterable[str], source, user_map: Mapping[str, str] | None = None) -> None:
    """Refuse two markers with one name; warn when two labels map onto one HBM-Gait name.

    Parameters
    ----------
    labels : iterable of str
        Marker labels as stored in the file, in file order (prefixes allowed).
    source : str or Path
        The file, for the messages.
    user_map : mapping, optional
        The session's ``[labels]`` map, as passed to :func:`gaittool.io.labels.map_labels`.

    Raises
    ------
    InputError
        When a label occurs twice (prefix stripped, case ignored).
    """
    from gaittool.io.labels import ALIASES, map_labels, strip_prefix

    labels = [lab for lab in labels if lab.strip() and not lab.startswith("*")]
    bare = [strip_prefix(lab).strip() for lab in labels]
    twice = [lab for lab, n in Counter(b.upper() for b in bare).items() if n > 1]
    if twice:
        where = [i + 1 for i, b in enumerate(bare) if b.upper() == twice[0]]
        raise InputError(source, f"names two markers {twice[0]} (marker columns {where[0]} and {where[1]}), "
                                 "so one of them was relabelled by mistake",
                         "rename the wrong one in the capture software (or give it another name in "
                         "session.toml [labels]) and export again")
    user = {k.strip().upper() for k in (user_map or {})}

    def priority(lab: str) -> int:  # as in map_labels: the user map wins, then the alias table's priority
        if lab.strip().upper() in user or strip_prefix(lab).upper() in user:
            return 100
        return ALIASES.get(strip_prefix(lab).upper(), ("", 0, ""))[1]

    own = {lab: map_labels([lab], user_map)[lab] for lab in labels}
    chosen = map_labels(labels, user_map)
    by_name: dict[tuple[str, int], list[str]] = {}
    for lab, name in own.items():
        by_name.setdefault((name, priority(lab)), []).append(lab)
    for (name, _), labs in by_name.items():
        if len(labs) > 1:  # an equal-priority tie: the choice is arbitrary, so say which one is used
            kept = next((lab for lab in labs if chosen[lab] == name), labs[0])
            others = ", ".join(lab for lab in labs if lab != kept)
            warnings.warn(f"{source}: markers {kept} and {others} both map onto the HBM-Gait marker {name}; "
                          f"{kept} is used as {name}", GaitWarning, stacklevel=3)


def marker_extent(markers: Mapping[str, np.ndarray]) -> float:
    """Median over frames of the largest coordinate range of the frame's finite markers (NaN if < 3 markers).

    markers : label -> (T, 3) float64, in the unit to be checked.
    """
    if not markers:
        return float("nan")
    X = np.stack([np.asarray(v, dtype=float) for v in markers.values()])   # (M, T, 3)
    ok = np.isfinite(X).all(axis=2)                                        # (M, T)
    enough = np.count_nonzero(ok, axis=0) >= 3
    if not enough.any():
        return float("nan")
    extent = np.zeros(X.shape[1])
    for c in range(3):   # one coordinate at a time, reduced over the markers (rows): 3x the (T, M, 3) reduction
        hi = np.where(ok, X[:, :, c], -np.inf).max(axis=0)
        lo = np.where(ok, X[:, :, c], np.inf).min(axis=0)
        np.maximum(extent, hi - lo, out=extent)
    return float(np.median(extent[enough]))


def check_marker_units(markers: Mapping[str, np.ndarray], source, *, unit: str, fix: str, size: bool = True) -> None:
    """Refuse markers (already scaled to metres by the declared ``unit``) whose size is not a person's.

    Parameters
    ----------
    markers : label -> (T, 3) float64, m
    source : str or Path
    unit : str
        The unit the file declared (``"mm"``, ``"cm"``, ``"m"``), for the message.
    fix : str
        How to set the unit in this format (``"set POINT:UNITS to mm"``).
    size : bool
        Check the size against a person's (False for files gaittool wrote itself, whose unit
        comes from SI data; the 100 m bound still applies). A cloud of extent 0 (all markers
        at one point) says nothing about the unit and passes.

    Raises
    ------
    InputError
        When the median extent lies outside :data:`BODY_EXTENT_M`, naming the likely
        unit; when a coordinate lies beyond :data:`MAX_COORDINATE_M`.
    """
    extent = marker_extent(markers)
    lo, hi = BODY_EXTENT_M
    if size and np.isfinite(extent) and extent > 0 and not lo <= extent <= hi:
        factor = 10.0 ** np.round(np.log10(extent / 1.0))
        declared = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}.get(unit, 1.0)
        likely = min(_LENGTH_UNITS, key=lambda s: abs(np.log10(s) - np.log10(declared / factor)))
        if abs(np.log10(likely) - np.log10(declared / factor)) < 0.5 and likely != declared:
            guess = f"the numbers look like {_LENGTH_UNITS[likely]}, not {unit}"
        else:
            guess = f"they are {factor:g} times the size of a person"
        raise InputError(source, f"holds markers spanning {extent:.3g} m in a frame (a walking person spans "
                                 f"about 1 m) with the unit {unit}: {guess}", fix)
    for label, xyz in markers.items():
        far = np.abs(np.nan_to_num(np.asarray(xyz, dtype=float))) > MAX_COORDINATE_M
        if far.any():
            frame = int(np.argmax(far.any(axis=1)))
            value = float(np.asarray(xyz)[frame][far[frame]][0])
            raise InputError(source, f"holds marker {label} at {value:.3g} m in frame {frame + 1}, beyond any "
                                     "gait lab, so the file is corrupt",
                             "copy the file again or re-export the trial from the capture software")


def check_vertical_force(vertical: np.ndarray, source, *, plate_names: Iterable[str] = (),
                         mass: float | None = None) -> None:
    """Refuse plate forces whose scale is not a person's weight.

    Parameters
    ----------
    vertical : (T, P) float64, N
        Vertical ground reaction of each plate (upward positive); NaN ignored.
    source : str or Path
    plate_names : iterable of str, optional
        For the message.
    mass : float, optional, kg
        Body mass; without it only the absolute bound :data:`MAX_VERTICAL_FORCE_N` applies.

    Raises
    ------
    InputError
        When a sample exceeds 20 kN, or a plate's mean over its loaded samples exceeds
        :data:`MAX_STANCE_BODY_WEIGHTS` body weights; the message gives the likely factor.
    """
    fz = np.atleast_2d(np.asarray(vertical, dtype=float).T).T
    names = list(plate_names) + [f"plate {p + 1}" for p in range(len(list(plate_names)), fz.shape[1])]
    weight = mass * _G if mass and mass > 0 else None
    for p in range(fz.shape[1]):
        f = fz[:, p][np.isfinite(fz[:, p])]
        loaded = f[f > _LOADED_N]
        if not loaded.size:
            continue
        peak, mean = float(np.abs(f).max()), float(loaded.mean())
        too_big = peak > MAX_VERTICAL_FORCE_N or (weight is not None and mean > MAX_STANCE_BODY_WEIGHTS * weight)
        if too_big:
            ref = weight if weight is not None else 700.0
            factor = 10.0 ** np.round(np.log10(mean / ref))
            bw = f", {mean / weight:.0f} times the body weight of {weight:.0f} N" if weight else ""
            raise InputError(source, f"has a mean vertical force of {mean / 1000:.4g} kN on {names[p]} during "
                                     f"contact (peak {peak / 1000:.4g} kN){bw}: the forces look "
                                     f"{factor:g} times too large (a unit or scale error)",
                             "export the forces in newtons (check the plate calibration and ANALOG:SCALE)")


INTER_ASIS_M = (0.08, 0.5)
"""Plausible inter-ASIS distance (m), children to large adults (adults ≈ 0.2-0.3 m)."""
PELVIS_MARKERS = ("LASIS", "RASIS", "LPSIS", "RPSIS")
"""HBM-Gait pelvis markers; every trial of a session needs at least one with data."""


def check_marker_data(markers: Mapping[str, np.ndarray], source) -> None:
    """Refuse a trial whose markers hold no position at all, or whose pelvis markers are all empty;
    warn when the median inter-ASIS distance lies outside :data:`INTER_ASIS_M` (a swapped label).

    markers : HBM name -> (T, 3) float64 (NaN missing; readers already turned (0, 0, 0) into NaN).

    Raises
    ------
    InputError
        No markers or no frames; every marker empty in every frame; or pelvis markers present by name but empty in every frame.
    """
    if not markers or not len(next(iter(markers.values()))):
        raise InputError(source, "has no marker frames", "check that the right file was exported, with its markers")
    filled = {k for k, v in markers.items() if np.isfinite(np.asarray(v, dtype=float)).all(axis=1).any()}
    if markers and not filled:
        raise InputError(source, f"has {len(markers)} markers but no recorded position in any frame "
                                 "(every sample is empty, NaN or 0, 0, 0)",
                         "check that the right file was exported, with its marker trajectories")
    pelvis = [n for n in PELVIS_MARKERS if n in markers]
    if pelvis and not any(n in filled for n in pelvis):
        raise InputError(source, f"has the pelvis markers {', '.join(pelvis)} but none of them holds a position "
                                 "in any frame", "fill or relabel the pelvis markers in the capture software")
    if "LASIS" in filled and "RASIS" in filled:
        d = np.linalg.norm(np.asarray(markers["LASIS"]) - np.asarray(markers["RASIS"]), axis=1)
        width = float(np.nanmedian(d))
        lo, hi = INTER_ASIS_M
        if not lo <= width <= hi:
            warnings.warn(f"{source}: the LASIS-RASIS distance is {width:.3g} m, outside the {lo}-{hi} m of a "
                          "pelvis: check the pelvis marker labels and the unit", GaitWarning, stacklevel=3)


def first_non_number(text: np.ndarray) -> str:
    """Where the first field of a 2-D array of number strings that is not a number sits, for a message:
    ``"'1x.5' on data row 7"`` (empty and ``nan`` fields count as numbers)."""
    for r, row in enumerate(text):
        for v in row:
            try:
                float(v or "nan")
            except ValueError:
                return f"{str(v)[:20]!r} on data row {r + 1}"
    return "a field"

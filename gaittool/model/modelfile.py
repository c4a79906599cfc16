"""The subject model file ``SUBJECT.model.json`` (DESIGN.md §4): versioned, validated JSON.

Holds the subject, the calibration methods and residuals, the skeleton geometry, per segment
its parent, joint location, mass, centre of mass and inertia, and the markers' segments,
local coordinates and weights. ``load_model`` rebuilds the compiled Model from it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gaittool._version import __version__
from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_text
from gaittool.dofs import DOF_NAMES, SEGMENT_NAMES, SEGMENT_PARENT
from gaittool.model.skeleton import Model, SkeletonGeometry, build_model

SCHEMA = "gaittool.model"
SCHEMA_VERSION = 1


def model_to_dict(model: Model) -> dict:
    """JSON-ready dict of a Model."""
    return {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "gaittool_version": __version__,
        "subject": _jsonable(model.subject),
        "calibration": _jsonable(model.calibration),
        "geometry": model.geometry.to_dict(),
        "dof_names": list(DOF_NAMES),
        "dof_active": model.dof_active.tolist(),
        "q_static": model.q_static.tolist(),
        "segments": [
            {"name": n, "parent": SEGMENT_NAMES[p] if p >= 0 else None,
             "joint_location": model.joint_offset[i].tolist(), "mass": float(model.mass[i]),
             "com": model.com[i].tolist(), "inertia": model.inertia[i].tolist()}
            for i, (n, p) in enumerate(zip(SEGMENT_NAMES, SEGMENT_PARENT))],
        "markers": [
            {"name": n, "segment": SEGMENT_NAMES[s], "local": model.marker_local[i].tolist(),
             "weight": float(model.marker_weight[i])}
            for i, (n, s) in enumerate(zip(model.marker_names, model.marker_segment))],
    }


def save_model(model: Model, path: str | Path) -> Path:
    """Write the model file atomically; returns its path."""
    path = Path(path)
    atomic_write_text(path, json.dumps(model_to_dict(model), indent=1))
    return path


def load_model(path: str | Path) -> Model:
    """Read and validate a model file; a broken or foreign file raises InputError."""
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(path, "does not exist", "run `gaittool calibrate` first") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, f"is not valid JSON ({exc.__class__.__name__})",
                         "re-create it with `gaittool calibrate`") from None
    if not isinstance(d, dict) or d.get("schema") != SCHEMA:
        raise InputError(path, "is not a gaittool model file", "give the SUBJECT.model.json that `gaittool calibrate` wrote")
    if d.get("schema_version") != SCHEMA_VERSION:
        raise InputError(path, f"has model schema version {d.get('schema_version')}, this gaittool reads {SCHEMA_VERSION}",
                         "re-run `gaittool calibrate`")
    try:
        if d["dof_names"] != list(DOF_NAMES):
            raise ValueError("DOF names differ")
        geometry = SkeletonGeometry.from_dict(d["geometry"])
        markers = {m["name"]: (m["segment"], np.asarray(m["local"], float), float(m["weight"])) for m in d["markers"]}
        model = build_model(geometry, markers=markers, subject=d["subject"],
                            dof_active=np.asarray(d["dof_active"], bool), q_static=np.asarray(d["q_static"], float),
                            calibration=d.get("calibration", {}))
        stored = np.array([s["mass"] for s in d["segments"]])
        if not np.allclose(stored, model.mass, rtol=1e-9):
            raise ValueError("segment masses do not match the subject")
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(path, f"is damaged ({exc})", "re-create it with `gaittool calibrate`") from None
    return model


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v

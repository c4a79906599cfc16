"""gaittool: offline clinical gait analysis with the HBM-Gait model.

Array convention (stated once here and in each module): axis 0 is the frame T, then the entity
(marker, segment, DOF, muscle), then the components; markers (T, M, 3) in metres, rotations
(T, S, 3, 3), q (T, 21) in DESIGN.md's DOF order, SI units inside (m, s, rad, N, N·m, kg).

The library API (imported lazily so that ``import gaittool`` stays cheap)::

    trial = gaittool.read_trial("walk01.c3d")
    session = gaittool.load_session("SESSION")
    model, path, _ = gaittool.calibrate(session)
    outputs = gaittool.solve(session)              # IK, filter, plates, ID, muscles, events
    pdf = gaittool.write_report_for_session("SESSION")

For notebooks (``gaittool/api.py``, ``docs/api.md``)::

    trial = gaittool.load("SESSION/gaittool/walk01.mox")   # time series, units, rate, events, cycles
    gaittool.run("SESSION")                                 # the whole pipeline, then the report
    rows, failed = gaittool.features(["ROOT"])              # one row per gait cycle
"""
from __future__ import annotations

import importlib

from gaittool._version import __version__
from gaittool.errors import GaitError, GaitWarning, InputError, SolveError

_LAZY = {
    "read_trial": ("gaittool.io.read", "read_trial"),
    "load_session": ("gaittool.session", "load_session"),
    "calibrate": ("gaittool.pipeline", "calibrate_session"),
    "calibrate_static": ("gaittool.model.calibrate", "calibrate_static"),
    "solve": ("gaittool.pipeline", "solve_session"),
    "compute_kinematics": ("gaittool.kinematics.solve", "compute_kinematics"),
    "inverse_dynamics": ("gaittool.dynamics.inverse", "inverse_dynamics"),
    "ground_reactions": ("gaittool.dynamics.forceplates", "ground_reactions"),
    "solve_muscles": ("gaittool.muscles.optimize", "solve_muscles"),
    "analyse_gait": ("gaittool.gait.parameters", "analyse_gait"),
    "read_results": ("gaittool.results.store", "read_results"),
    "write_report": ("gaittool.report.pdf", "write_report"),
    "write_report_for_session": ("gaittool.pipeline", "report_session"),
    "load_model": ("gaittool.model.modelfile", "load_model"),
    "load": ("gaittool.api", "load"),
    "run": ("gaittool.api", "run"),
    "features": ("gaittool.api", "features"),
}

__all__ = ["__version__", "GaitError", "GaitWarning", "InputError", "SolveError", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'gaittool' has no attribute {name!r}")

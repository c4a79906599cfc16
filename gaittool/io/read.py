"""One entry point for every supported mocap export: :func:`read_trial` dispatches on the extension."""
from __future__ import annotations

from pathlib import Path

from gaittool.errors import InputError
from gaittool.io.plausibility import check_marker_data
from gaittool.io.trial import Trial

SUFFIXES = (".c3d", ".trc", ".txt", ".tsv")
"""File extensions :func:`read_trial` reads."""


def read_trial(
    path: str | Path,
    *,
    label_map: dict[str, str] | None = None,
    vertical: str | None = None,
    forward: str | None = None,
    grf: str | Path | None = None,
) -> Trial:
    """Read a C3D, TRC (+ OpenSim GRF .mot) or D-Flow TSV into a canonical-frame Trial.

    Parameters
    ----------
    path : str or Path
        ``.c3d`` (:func:`gaittool.io.c3d.read_c3d`), ``.trc`` (:func:`gaittool.io.trc.read_trc`),
        ``.txt`` / ``.tsv`` (:func:`gaittool.io.dflow.read_dflow`).
    label_map : dict, optional
        User ``{file label: HBM name}``.
    vertical, forward : str, optional
        Frame overrides (file axes such as ``"y"``, ``"-x"``).
    grf : str or Path, optional
        OpenSim .mot with the forces of a TRC trial; default: ``NAME_grf.mot`` beside ``NAME.trc``.

    Raises
    ------
    InputError
        Missing file, unknown extension, any reader error, or markers without any recorded
        position (:func:`gaittool.io.plausibility.check_marker_data`).
    """
    path = Path(path)
    trial = _read(path, label_map=label_map, vertical=vertical, forward=forward, grf=grf)
    check_marker_data(trial.markers, path)
    return trial


def _read(path: Path, *, label_map, vertical, forward, grf) -> Trial:
    if not path.exists():
        raise InputError(path, "does not exist", "check the file name and folder")
    if path.is_dir():
        raise InputError(path, "is a folder, not a trial file", "give a .c3d, .trc or D-Flow .txt file")
    suffix = path.suffix.lower()
    if suffix == ".c3d":
        from gaittool.io.c3d import read_c3d

        if grf is not None:
            raise InputError(path, "is a C3D file, which carries its own force plates, but a .mot was given",
                             "drop the GRF file for C3D trials")
        return read_c3d(path, label_map=label_map, vertical=vertical, forward=forward)
    if suffix == ".trc":
        from gaittool.io.trc import read_trc

        if grf is None:
            guess = path.with_name(path.stem + "_grf.mot")
            grf = guess if guess.is_file() else None
        return read_trc(path, label_map=label_map, vertical=vertical, forward=forward, grf=grf)
    if suffix in (".txt", ".tsv"):
        from gaittool.io.dflow import read_dflow

        return read_dflow(path, label_map=label_map, vertical=vertical, forward=forward)
    raise InputError(path, f"has the extension {path.suffix or '(none)'!r}, which gaittool does not read",
                     "give a .c3d, .trc or D-Flow .txt/.tsv file")

"""``gaittool inspect FILE|SESSION``: the pre-flight check of a trial or a session.

Besides trials, it explains the two companion files a session may hold: an OpenSim ``.mot`` is
shown as the force file of its TRC trial (``NAME_grf.mot`` beside ``NAME.trc``, read together),
and a D-Flow record-module file is read for its belt speeds and events.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from gaittool.errors import InputError
from gaittool.io.labels import HBM_MARKERS


def _longest_run(valid: np.ndarray) -> int:
    """Longest run of False in a boolean vector (the longest gap, frames)."""
    bad = np.concatenate([[0], (~valid).astype(np.int8), [0]])
    d = np.diff(bad)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return int((ends - starts).max()) if len(starts) else 0


def inspect_trial(path: str | Path, *, label_map=None, vertical=None, forward=None, grf=None) -> dict:
    """The pre-flight summary of one trial as plain data (what ``inspect --json`` prints).

    Keys: file, rate_hz, frames, duration_s, up_axis, forward_axis, rotation, markers
    (per HBM name: file label, % valid, longest gap in frames; missing names listed),
    other_markers, plates (name, type, size m, peak vertical force N), events, subject, belts.
    """
    from gaittool.io.plates import plate_loads
    from gaittool.io.frame import axis_name
    from gaittool.io.read import read_trial
    from gaittool.session import stand_in_warnings

    t = read_trial(path, label_map=label_map, vertical=vertical, forward=forward, grf=grf)
    R = t.rotation
    markers = {}
    for name in HBM_MARKERS:
        if name in t.markers:
            valid = np.isfinite(t.markers[name]).all(axis=1)
            markers[name] = {"label": t.original_labels.get(name, name),
                             "valid_pct": round(100.0 * valid.mean(), 1) if len(valid) else 0.0,
                             "longest_gap_frames": _longest_run(valid)}
    plates = []
    for p in t.force_plates:
        w = plate_loads(p, point_rate=t.rate)
        edges = np.linalg.norm(np.diff(np.vstack([p.corners, p.corners[:1]]), axis=0), axis=1)
        fz = w["force"][:, 2]
        plates.append({"name": p.name, "type": p.type, "size_m": [round(float(edges[0]), 3), round(float(edges[1]), 3)],
                       "peak_vertical_force_n": round(float(np.nanmax(fz)), 1) if len(fz) else 0.0})
    return {
        "file": str(path), "rate_hz": t.rate, "frames": t.n_frames, "duration_s": round(t.n_frames / t.rate, 3),
        "up_axis": axis_name(R[2]), "forward_axis": axis_name(R[0]), "rotation": R.round(6).tolist(),
        "markers": markers, "missing_markers": [n for n in HBM_MARKERS if n not in t.markers],
        "other_markers": sorted(k for k in t.markers if k not in HBM_MARKERS),
        "plates": plates,
        "events": [{"label": e.label, "side": e.side, "time_s": round(e.time, 4)} for e in t.events],
        "subject": t.subject,
        "belts": {k: round(float(np.nanmean(v)), 3) for k, v in t.belt_speeds.items()},
        "stand_ins": stand_in_warnings(t),
    }


def _mot_header(path: Path) -> list[str]:
    """Column names of an OpenSim .mot/.sto file (the line after ``endheader``)."""
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.strip().lower() == "endheader":
                    return next(fh, "").split()
    except OSError as exc:
        raise InputError(path, f"cannot be read ({exc.strerror})", "check the file and its permissions") from None
    return []


def mot_trial(path: str | Path) -> Path:
    """The TRC trial whose force file an OpenSim ``.mot`` is, or an InputError saying what it is instead."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    columns = _mot_header(path)
    if not any("force" in c.lower() for c in columns):
        kind = "an OpenSim motion (coordinates) file" if columns else "not an OpenSim .mot file with an endheader line"
        raise InputError(path, f"is {kind}, not ground reaction forces; gaittool reads .mot files only as "
                         "the force file of a TRC trial", "inspect the trial's .trc (forces in NAME_grf.mot beside it)")
    stem = path.stem[:-4] if path.stem.lower().endswith("_grf") else path.stem
    trc = path.with_name(stem + ".trc")
    if not trc.is_file() or not path.stem.lower().endswith("_grf"):
        raise InputError(path, f"is an OpenSim force file whose TRC trial {stem}.trc is not beside it",
                         f"put the markers in {stem}.trc and name the forces {stem}_grf.mot")
    return trc


def inspect_record(path: str | Path) -> dict:
    """The summary of a D-Flow record-module file: duration, mean belt speeds and events."""
    from gaittool.io.dflow import read_dflow_record

    r = read_dflow_record(path)
    return {"file": str(path), "kind": "D-Flow record module", "duration_s": round(float(r.time[-1] - r.time[0]), 3),
            "rows": int(len(r.time)), "belts": {k: round(float(np.nanmean(v)), 3) for k, v in r.speeds.items()},
            "events": [{"label": lab, "time_s": round(t, 4)} for lab, t in r.events]}


def _print_record(info: dict) -> None:
    e = typer.echo
    e(f"{info['file']}: a D-Flow record-module file (belt speeds and events, no markers); it goes with "
      "the mocap-module file of the same number (mocap-module-NNN.txt beside record-module-NNN.txt)")
    e(f"  {info['rows']} rows over {info['duration_s']:g} s")
    if info["belts"]:
        e("  belt speed (mean m/s): " + ", ".join(f"{k} {v:.2f}" for k, v in info["belts"].items()))
    e("  events: " + (", ".join(f"{ev['label']} at {ev['time_s']:g} s" for ev in info["events"]) or "none"))


def _print(info: dict) -> None:
    e = typer.echo
    e(f"{info['file']}")
    e(f"  {info['frames']} frames at {info['rate_hz']:g} Hz ({info['duration_s']:g} s); "
      f"up axis {info['up_axis']}, walking direction {info['forward_axis']} (file axes)")
    e(f"  {'marker':<8}{'file label':<18}{'valid %':>8}{'longest gap':>13}")
    for name, m in info["markers"].items():
        e(f"  {name:<8}{m['label']:<18}{m['valid_pct']:>8.1f}{m['longest_gap_frames']:>13d}")
    for note in info.get("stand_ins", ()):
        e(f"  note: {note}")
    if info["missing_markers"]:
        e(f"  missing HBM markers: {' '.join(info['missing_markers'])}")
    if info["other_markers"]:
        e(f"  other labels kept: {len(info['other_markers'])}")
    for p in info["plates"]:
        e(f"  plate {p['name']}: type {p['type']}, {p['size_m'][0]:.2f} x {p['size_m'][1]:.2f} m, "
          f"peak vertical force {p['peak_vertical_force_n']:.0f} N")
    if info["events"]:
        counts: dict[str, int] = {}
        for ev in info["events"]:
            key = f"{ev['side']} {ev['label']}".strip()
            counts[key] = counts.get(key, 0) + 1
        e("  events: " + ", ".join(f"{k} x{n}" for k, n in counts.items()))
    else:
        e("  events: none")
    if info["subject"]:
        e("  subject: " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in info["subject"].items()))
    if info["belts"]:
        e("  belt speed (mean m/s): " + ", ".join(f"{k} {v:.2f}" for k, v in info["belts"].items()))


def register(app: typer.Typer) -> None:
    """Add the ``inspect`` command to the app."""

    @app.command("inspect")
    def inspect_cmd(
        target: Annotated[Path, typer.Argument(help="A trial file (.c3d, .trc, D-Flow .txt) or a session folder.")],
        as_json: Annotated[bool, typer.Option("--json", help="Print JSON for scripts.")] = False,
    ) -> None:
        """Pre-flight check: rate, frames, HBM markers found and missing, gaps, plates, events, subject, frame."""
        from gaittool.session import load_session

        if target.is_dir() or target.name == "session.toml":
            s = load_session(target)
            c = s.config
            trials = []
            for p in s.trials:  # a pre-flight check reports every unreadable trial, not just the first
                try:
                    trials.append(inspect_trial(p, label_map=c.labels or None, vertical=c.frame.vertical,
                                                forward=c.frame.forward))
                except InputError as exc:
                    trials.append({"file": str(p), "error": str(exc)})
            roles = session_roles(s)
            out = {"session": str(s.folder), "static": str(s.static) if s.static else None,
                   "walking": [str(p) for p in s.walking], "roles": roles, "subject": s.subject,
                   "estimates": s.estimates, "conflicts": s.conflicts, "notes": s.notes, "warnings": s.warnings,
                   "trials": trials}
            failed = [t for t in trials if "error" in t]
            if as_json:
                typer.echo(json.dumps(out, indent=2, default=str))
            else:
                typer.echo(f"session {s.folder}: static {s.static.name if s.static else '(none)'}, "
                           f"{len(s.walking)} walking trial(s)")
                for name, role in roles.items():
                    typer.echo(f"  {name}: {role}")
                for msg in s.notes:
                    typer.echo(f"note: {msg}")
                typer.echo("subject: " + (", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                                    for k, v in s.subject.items()) or "(none)"))
                for msg in s.warnings:
                    typer.echo(f"warning: {msg}")
                for msg in s.conflicts:
                    typer.echo(f"conflict: {msg}")
                for info in trials:
                    if "error" in info:
                        typer.echo(f"error: {info['error']}", err=True)
                    else:
                        _print(info)
            if failed:
                raise typer.Exit(code=InputError.exit_code)
            return
        from gaittool.session import is_record_module

        if target.suffix.lower() == ".mot":
            trc = mot_trial(target)
            info = inspect_trial(trc, grf=target)
            info["force_file"] = str(target)
            if as_json:
                typer.echo(json.dumps(info, indent=2, default=str))
            else:
                typer.echo(f"{target} is the force file of the TRC trial {trc.name} (OpenSim ground reactions, "
                           "read with it); that trial:")
                _print(info)
            return
        if target.suffix.lower() in (".txt", ".tsv") and target.is_file() and is_record_module(target):
            info = inspect_record(target)
            if as_json:
                typer.echo(json.dumps(info, indent=2, default=str))
            else:
                _print_record(info)
            return
        info = inspect_trial(target)
        if as_json:
            typer.echo(json.dumps(info, indent=2, default=str))
        else:
            _print(info)


def session_roles(session) -> dict[str, str]:
    """File name -> its role in the session (``static``, ``functional hip (left)``, ``walking``)."""
    roles = {}
    for key, label in (("static", "static"), ("functional_hip_left", "functional hip (left)"),
                       ("functional_hip_right", "functional hip (right)"),
                       ("functional_knee_left", "functional knee (left)"),
                       ("functional_knee_right", "functional knee (right)")):
        p = getattr(session, key)
        if p is not None:
            name = Path(p).name
            roles[name] = f"{roles[name]}, {label}" if name in roles else label
    for p in session.walking:
        roles[Path(p).name] = "walking"
    return roles

"""``gaittool inspect FILE|SESSION``: the pre-flight check of a trial or a session.

Besides trials, it explains the two companion files a session may hold: an OpenSim ``.mot`` is
shown as the force file of its TRC trial (``NAME_grf.mot`` beside ``NAME.trc``, read together),
and a D-Flow record-module file is read for its belt speeds and events.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from gaittool.errors import InputError
from gaittool.io.preflight import inspect_record, inspect_trial, mot_trial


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

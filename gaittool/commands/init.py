"""``gaittool init SESSION [--force]``: write a commented ``session.toml`` from what the files hold.

The file names the trials by role (as discovery found them, by name or by content), writes as
comments the subject values found in the files and those gaittool would estimate, the label
mappings it proposes and the markers it leaves unmapped. Unedited, it lets ``gaittool report``
run; where a value no file gives is needed (the body mass, with no plates under the static), the
command says which line to fill in. An existing ``session.toml`` is kept unless ``--force``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from gaittool.errors import InputError

_ROLE_KEYS = ("static", "functional_hip_left", "functional_hip_right", "functional_knee_left",
              "functional_knee_right")
_UNITS = {"mass": "kg", "height": "m", "left_knee_width": "m", "right_knee_width": "m", "left_ankle_width": "m",
          "right_ankle_width": "m", "marker_diameter": "m"}


def _toml_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (int, bool)):
        return str(v).lower()
    return json.dumps(str(v))


def _rel(folder: Path, p: Path) -> str:
    try:
        return str(Path(p).relative_to(folder))
    except ValueError:
        return str(p)


def session_toml_text(session, trial_infos: list[dict]) -> tuple[str, list[str]]:
    """The text of a commented session.toml for a loaded session, and the lines left to fill in.

    ``trial_infos`` are :func:`gaittool.io.preflight.inspect_trial` summaries of its trials.
    """
    from gaittool._version import __version__
    from gaittool.io.labels import HBM_MARKERS, SACRAL_LABELS, strip_prefix
    from gaittool.model.markerset import HBM as HBM_SPECS
    from gaittool.model.markerset import PIG_VIRTUAL_POINT, UPPER_BODY_LABEL
    from gaittool.session import SubjectConfig

    folder = session.folder
    lines = [f"# session.toml written by `gaittool init` (gaittool {__version__}) from the files in {folder}.",
             "# Every key is optional; edit what is wrong. Values only in comments are what gaittool",
             "# found or estimates by itself: write them without the '#' to fix them.", ""]
    todo: list[str] = []
    static_name = Path(session.static).name if session.static else "the static trial"
    lines.append("[subject]")
    given = {k: v for k, v in session.subject.items() if k not in session.estimates}
    for key in (f.name for f in SubjectConfig.__dataclass_fields__.values()):
        unit = f"  # {_UNITS[key]}" if key in _UNITS else ""
        if key in session.estimates:
            e = session.estimates[key]
            lines.append(f"# {key} = {_toml_value(e['value'])}{unit}, ESTIMATED {e['method']}: measure it and write it here")
        elif key in given:
            lines.append(f"# {key} = {_toml_value(given[key])}{unit}, found in {static_name}")
        elif key == "mass":
            lines.append(f"# mass =      # kg  <- FILL IN: no file gives the body mass and {static_name} "
                         "does not stand on force plates")
            todo.append(f"line {len(lines)}: write the body mass in kg (mass = 72.5) and remove the '#'")
        elif key == "height":
            lines.append("# height =    # m  <- FILL IN: no file gives it and the static markers do not allow an estimate")
            todo.append(f"line {len(lines)}: write the standing height in m (height = 1.75) and remove the '#'")
        elif key == "sex":
            lines.append('# sex = "male"  # or "female": selects the de Leva (1996) segment table (male when absent)')
    lines.append("")
    lines.append("[trials]")
    roles = {k: getattr(session, k) for k in _ROLE_KEYS}
    for key, p in roles.items():
        if p is not None:
            lines.append(f'{key} = {json.dumps(_rel(folder, p))}')
    if session.static is None:
        lines.append('# static = "..."  <- FILL IN: no file looks like a static trial')
        todo.append(f"line {len(lines)}: name the static (standing) trial and remove the '#'")
    lines.append("walking = [" + ", ".join(json.dumps(_rel(folder, p)) for p in session.walking) + "]")
    for note in session.notes:
        lines.append(f"# {note}")
    lines.append("")
    infos = [i for i in trial_infos if "error" not in i]
    mapped: dict[str, str] = {}
    unmapped: set[str] = set()
    missing: set[str] = set(HBM_MARKERS)
    for info in infos:
        for name, m in info["markers"].items():
            if m["label"] != name:
                mapped.setdefault(m["label"], name)
        missing &= set(info["missing_markers"])
        unmapped |= {n for n in info["other_markers"] if not PIG_VIRTUAL_POINT.match(n)}
    lines.append("[labels]")
    lines.append("# File label -> HBM-Gait name. gaittool maps these by itself; write a line without the '#'")
    lines.append("# to change one, or add one for a label it does not know.")
    sacral = sorted({lab for lab in mapped if strip_prefix(lab).upper() in SACRAL_LABELS})
    for label, name in sorted(mapped.items(), key=lambda kv: kv[1]):
        if label not in sacral:
            lines.append(f"# {json.dumps(label)} = {json.dumps(name)}")
    for label in sacral:
        lines.append(f"# ({label}, a single sacral marker, stands in for both LPSIS and RPSIS)")
    for w in session.warnings:
        if " is taken from " in w:
            lines.append(f"# ({w})")
    if missing:
        lines.append("# HBM-Gait markers found in no trial: " + " ".join(sorted(missing, key=HBM_MARKERS.index)))
    lines.append("")
    lines.append("[segments]")
    lines.append("# Markers left unmapped are extra tracking markers: calibration puts each on the segment it")
    lines.append("# moves with (rigidity across the trials; the model file lists the assignment). Pin one with")
    lines.append('# "MARKER" = "RFemur" (Pelvis, Thorax, RFemur, LFemur, RShank, LShank, RFoot, LFoot).')
    upper = sorted(n for n in unmapped if UPPER_BODY_LABEL.search(n) and n not in HBM_SPECS)
    tracked = sorted(n for n in unmapped if n not in upper)
    if tracked:
        lines.append("# unmapped: " + " ".join(tracked))
    if upper:
        lines.append("# head and arm markers, not tracked unless pinned here: " + " ".join(upper))
    treadmill = any(i.get("treadmill") for i in infos)
    lines.append("")
    lines.append("[treadmill]")
    estimates = [(Path(i["file"]).name, i["belt_estimate"]) for i in infos if i.get("belt_estimate")]
    if treadmill and not any(i["belts"] for i in infos):
        v = f"{estimates[0][1]:.2f}" if estimates else "1.0"
        lines.append(f"# belt_speed = {v}  # m/s: the walking trials look like treadmill walking and carry no belt")
        lines.append("#   speed; gaittool estimates it from the stance feet of each trial unless you give it here"
                     + (f" ({estimates[0][0]}: {estimates[0][1]:.3f} m/s)" if estimates else ""))
    else:
        lines.append("# belt_speed = 1.0  # m/s, for treadmill trials whose files carry no belt speed")
    return "\n".join(lines) + "\n", todo


def register(app: typer.Typer) -> None:
    """Add the ``init`` command to the app."""

    @app.command("init")
    def init_cmd(
        session: Annotated[Path, typer.Argument(help="Session folder (the trial files).")],
        force: Annotated[bool, typer.Option("--force", help="Overwrite an existing session.toml.")] = False,
    ) -> None:
        """Write a commented session.toml from what the session's files hold (trials by role, subject, labels)."""
        from gaittool.io.preflight import inspect_trial
        import numpy as np

        from gaittool.gait.parameters import estimate_belt_speed, is_treadmill
        from gaittool.io.atomic import atomic_write_text
        from gaittool.io.read import read_trial
        from gaittool.session import SESSION_FILE, load_session

        if not session.is_dir():
            raise InputError(session, "is not a folder", "give the session folder that holds the trial files")
        toml = session / SESSION_FILE
        if toml.exists() and not force:
            raise InputError(toml, "already exists", "edit it, or run `gaittool init --force` to overwrite it")
        s = load_session(session, ignore_toml=True)
        infos = []
        for p in s.trials:
            try:
                info = inspect_trial(p)
                if p in s.walking:
                    t = read_trial(p)
                    info["treadmill"] = is_treadmill(t.markers, rate_hz=t.rate, belt_speeds=t.belt_speeds)
                    if info["treadmill"] and not t.belt_speeds and t.events:
                        v = estimate_belt_speed(t.markers, t.events, rate_hz=t.rate)
                        info["belt_estimate"] = v if np.isfinite(v) else None
                infos.append(info)
            except InputError as exc:
                infos.append({"file": str(p), "error": str(exc)})
        text, todo = session_toml_text(s, infos)
        atomic_write_text(toml, text)
        typer.echo(f"wrote {toml}")
        for name, p in ((k, getattr(s, k)) for k in _ROLE_KEYS):
            if p is not None:
                typer.echo(f"  {name}: {Path(p).name}")
        for p in s.walking:
            typer.echo(f"  walking: {Path(p).name}")
        for note in s.notes:
            typer.echo(f"note: {note}")
        for w in s.warnings:
            typer.echo(f"warning: {w}")
        for info in infos:
            if "error" in info:
                typer.echo(f"error: {info['error']}", err=True)
        for item in todo:
            typer.echo(f"fill in {toml} {item}")
        if not todo:
            typer.echo("`gaittool report` can run on it as it is.")

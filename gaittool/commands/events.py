"""``gaittool events SESSION``: gait events, cycles and spatio-temporal parameters, printed as a table."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Json, Output, Quiet, Verbose, json_number

_SIDE = {"L": "left", "R": "right", "": ""}


def describe_disagreement(d, rate_hz: float) -> str:
    """One event disagreement ``(side, label, time, (reference, other), frames)`` (gait/events.py) as a sentence.

    ``frames`` is (other - reference), so a positive value puts the other method's event later.
    """
    side, label, time, (ref, other), frames = d
    ms = 1000.0 * abs(frames) / rate_hz
    when = "later" if frames > 0 else "earlier"
    who = " ".join(x for x in (_SIDE.get(side, side), label.lower()) if x)
    return (f"{who[:1].upper() + who[1:]} at {time:.3f} s: {other} puts it {abs(frames):.1f} frames "
            f"({ms:.0f} ms) {when} than {ref}.")


def gait_json(gait, rate_hz: float) -> dict:
    """Events, cycles, parameters, disagreements and notes of one trial as the ``--json`` fields (docs/cli.md)."""
    from gaittool.gait.parameters import PARAMETERS

    params = {}
    for name, per_side in gait.parameters.items():
        unit = PARAMETERS[name][1] if name in PARAMETERS else ""
        params[name] = {"unit": unit, **{(side or "both"): {"mean": json_number(m), "sd": json_number(sd), "n": int(n)}
                                         for side, (m, sd, n) in per_side.items()}}
    return {
        "events": [{"side": e.side, "label": e.label, "time": json_number(e.time), "method": e.method}
                   for e in gait.events],
        "cycles": [{"side": c.side, "start": json_number(c.start), "end": json_number(c.end),
                    "foot_off": json_number(c.foot_off), "valid_kinematics": bool(c.valid_kinematics),
                    "valid_kinetics": bool(c.valid_kinetics), "reason": c.reason} for c in gait.cycles],
        "parameters": params,
        "disagreements": [{"side": d[0], "label": d[1], "time": json_number(d[2]), "methods": list(d[3]),
                           "frames": json_number(d[4]), "text": describe_disagreement(d, rate_hz)}
                          for d in gait.disagreements],
        "notes": list(gait.notes),
    }


def register(app: typer.Typer) -> None:
    """Add the ``events`` command to the app."""

    @app.command("events")
    def events(
        session: Annotated[Path, typer.Argument(metavar="SESSION", help="Session folder (or its session.toml).")],
        trial: Annotated[Optional[list[Path]], typer.Option("--trial", help="Only these walking trials.")] = None,
        events_from: Annotated[str, typer.Option("--events", help="'detect' (plates, foot velocity, Zeni) or "
                                                 "'file': the events stored in the input files.")] = "detect",
        as_json: Json = False, quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Detect events (plates, Zeni, foot velocity), cut gait cycles, compute the parameters; write the results."""
        from gaittool.gait.parameters import format_gait_table
        from gaittool.pipeline import session_options, solve_session
        from gaittool.session import load_session

        out = Output(quiet, verbose, as_json)
        if events_from not in ("detect", "file"):
            from gaittool.errors import InputError
            raise InputError("--events", f"is {events_from!r}", "use --events detect or --events file")
        s = load_session(session)
        options = session_options(s, use_file_events=events_from == "file")
        with out.progress("events") as progress:
            outs = solve_session(s, options=options, trials=[t.resolve() for t in trial] if trial else None,
                                 progress=progress)
        for o in outs:
            rate = o.kinematics.rate
            out.say(f"{o.path.stem}: {len(o.gait.events)} events "
                    f"({', '.join(sorted({e.method for e in o.gait.events}))})")
            out.say(format_gait_table(o.gait))  # the table ends with the trial's notes
            for d in o.gait.disagreements:
                out.say(f"  disagreement: {describe_disagreement(d, rate)}")
            for e in o.gait.events:
                out.detail(f"  {e.time:8.3f} s  {_SIDE.get(e.side, e.side):<5} {e.label:<12} {e.method}")
        out.emit("events", {"session": str(s.folder), "trials": [
            {"trial": o.path.stem, "file": o.trial.source, "results": str(o.path), "rate_hz": o.kinematics.rate, **gait_json(o.gait, o.kinematics.rate)}
            for o in outs]})

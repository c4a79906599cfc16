"""``gaittool solve SESSION``: IK, filtering, force plates, inverse dynamics, muscles and events."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Json, Output, Quiet, Verbose, json_number


def register(app: typer.Typer) -> None:
    """Add the ``solve`` command to the app."""

    @app.command("solve")
    def solve(
        session: Annotated[Path, typer.Argument(metavar="SESSION", help="Session folder (or its session.toml).")],
        trial: Annotated[Optional[list[Path]], typer.Option("--trial", help="Only these walking trials.")] = None,
        cutoff: Annotated[Optional[float], typer.Option("--cutoff", help="Low-pass cut-off, Hz (default 6, max 20).")] = None,
        no_muscles: Annotated[bool, typer.Option("--no-muscles", help="Skip the muscle force estimation.")] = False,
        force: Annotated[bool, typer.Option("--force", help="Recompute even what is up to date.")] = False,
        as_json: Json = False, quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Solve every walking trial of a session and write TRIAL.mox + TRIAL.gaittool.json."""
        from gaittool.commands.events import gait_json
        from gaittool.pipeline import session_options, solve_session
        from gaittool.session import load_session

        out = Output(quiet, verbose, as_json)
        s = load_session(session)
        options = session_options(s, cutoff_hz=cutoff, muscles=False if no_muscles else None)
        with out.progress("solve") as progress:
            outs = solve_session(s, force=force, options=options, trials=[t.resolve() for t in trial] if trial else None,
                                 progress=progress)
        for o in outs:
            out.say(format_solve_summary(o))
        out.emit("solve", {"session": str(s.folder), "options": options.as_dict(),
                           "trials": [{**solve_json(o), **gait_json(o.gait, o.kinematics.rate)} for o in outs]})


def solve_json(o) -> dict:
    """The solve figures of one trial as ``--json`` fields (docs/cli.md), SI units."""
    import numpy as np

    k = o.kinematics
    doc = {"trial": o.path.stem, "file": o.trial.source, "results": str(o.path),
           "frames": int(len(k.time)), "rate_hz": float(k.rate),
           "marker_rms_m": {"mean": json_number(np.nanmean(k.frame_rms)), "max": json_number(np.nanmax(k.frame_rms))},
           "dof_frames": {"bridged": int((k.dof_status == 1).sum()), "missing": int((k.dof_status == 2).sum())},
           "pelvis_residual_force_n": None, "largest_reserve_nm": None,
           "valid_cycles": {"kinematics": sum(c.valid_kinematics for c in o.gait.cycles),
                            "kinetics": sum(c.valid_kinetics for c in o.gait.cycles), "total": len(o.gait.cycles)}}
    if o.dynamics is not None:
        f = np.linalg.norm(o.dynamics.tau[:, :3], axis=1)
        doc["pelvis_residual_force_n"] = {"rms": json_number(np.sqrt(np.nanmean(f ** 2))), "peak": json_number(np.nanmax(f))}
    if o.muscles is not None:
        doc["largest_reserve_nm"] = json_number(max(float(np.nanmax(np.abs(o.muscles.reserve[s]))) for s in "RL"))
    return doc


def _residual_line(o) -> str:
    """The pelvis residual force over the frames whose every load was measured (the headline), then
    over all frames, labelled: beside the plates a foot's load is unknown and appears as residual."""
    import numpy as np

    from gaittool.dynamics.residuals import measured_frames, pelvis_residuals

    f = np.linalg.norm(o.dynamics.tau[:, :3], axis=1)
    every = (f"  pelvis residual force over all frames (a foot beside the plates is not measured): "
             f"RMS {np.sqrt(np.nanmean(f ** 2)):.1f} N, peak {np.nanmax(f):.1f} N")
    r = pelvis_residuals(o.dynamics.tau, o.dynamics.mass, measured_frames(o.kinematics.time, o.gait.cycles))
    if not r["frames"]:
        return "  pelvis residual force: no frame has every load measured (both feet on plates or in swing)\n" + every
    return (f"  pelvis residual force RMS {r['force_rms_N']:.1f} N ({r['force_rms_percent_bw']:.1f} % BW), "
            f"peak {r['force_max_N']:.1f} N over the {r['frames']} frames with every load measured\n" + every)


def format_solve_summary(o) -> str:
    """Plain-text summary of one solved trial: frames, marker fit, residuals, reserves, cycles, notes."""
    import numpy as np

    k = o.kinematics
    lines = [f"{o.path}", f"  frames {len(k.time)} at {k.rate:g} Hz; marker RMS mean "
             f"{1000 * np.nanmean(k.frame_rms):.1f} mm, max {1000 * np.nanmax(k.frame_rms):.1f} mm; "
             f"bridged DOF-frames {int((k.dof_status == 1).sum())}, missing {int((k.dof_status == 2).sum())}"]
    if o.dynamics is not None:
        lines.append(_residual_line(o))
    else:
        lines.append("  no force plates: kinematics only")
    if o.muscles is not None:
        r = max(float(np.nanmax(np.abs(o.muscles.reserve[s]))) for s in "RL")
        lines.append(f"  muscles: {len(o.muscles.names)} per leg; largest reserve moment {r:.2f} N m")
    lines.append(f"  cycles: {sum(c.valid_kinematics for c in o.gait.cycles)} valid kinematic, "
                 f"{sum(c.valid_kinetics for c in o.gait.cycles)} valid kinetic of {len(o.gait.cycles)}")
    for n in o.gait.notes:
        lines.append(f"  note: {n}")
    return "\n".join(lines)

"""``gaittool calibrate SESSION``: build and save the subject model from the static trial."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gaittool.commands._output import Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``calibrate`` command to the app."""

    @app.command("calibrate")
    def calibrate(
        session: Annotated[Path, typer.Argument(metavar="SESSION", help="Session folder (or its session.toml).")],
        force: Annotated[bool, typer.Option("--force", help="Recalibrate even if the model file is up to date.")] = False,
        quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Calibrate the HBM-Gait subject model (static + optional functional trials) and print a summary."""
        from gaittool.pipeline import calibrate_session
        from gaittool.session import load_session

        out = Output(quiet, verbose)
        s = load_session(session)
        with out.progress("calibrate") as progress:
            model, path, ran = calibrate_session(s, force=force, progress=progress)
        out.say(format_model_summary(model, path, ran))


def format_model_summary(model, path: Path, ran: bool) -> str:
    """A plain-text summary: joint centres, segment lengths and masses, methods, residuals, warnings."""
    import numpy as np

    from gaittool.dofs import SEGMENT_NAMES

    cal = model.calibration
    g = model.geometry
    lines = [f"model {'written' if ran else 'up to date'}: {path}",
             f"subject: {model.subject.get('mass'):g} kg, {model.subject.get('height'):g} m, {model.subject.get('sex')}",
             "methods: " + ", ".join(f"{k} {v}" for k, v in cal.get("methods", {}).items())]
    lines.append("joint centres in the static pose (mm, lab frame):")
    for name, xyz in cal.get("joint_centres_static", {}).items():
        lines.append(f"  {name:<7} " + " ".join(f"{1000 * v:8.1f}" for v in xyz))
    lines.append(f"inter-HJC distance: {1000 * np.linalg.norm(g.hip['R'] - g.hip['L']):.1f} mm")
    lines.append("segment lengths (mm): " + ", ".join(
        f"{s}thigh {1000 * g.thigh_length[s]:.0f}, {s}shank {1000 * g.shank_length[s]:.0f}" for s in "RL"))
    lines.append("segment masses (kg): " + ", ".join(f"{n} {m:.2f}" for n, m in zip(SEGMENT_NAMES, model.mass)))
    res = cal.get("static_residuals_mm", {})
    if res:
        worst = max(res, key=res.get)
        lines.append(f"static fit residual: max {res[worst]:.2f} mm ({worst})")
    for w in cal.get("warnings", []):
        lines.append(f"warning: {w}")
    for c in cal.get("conflicts", []):
        lines.append(f"conflict: {c}")
    return "\n".join(lines)

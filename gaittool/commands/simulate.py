"""``gaittool simulate OUTDIR``: write a synthetic session with ground truth (``gaittool.simulate``)."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command to the app."""

    @app.command("simulate")
    def simulate(
        outdir: Annotated[Path, typer.Argument(metavar="OUTDIR", help="Folder to write the session into (created if absent).")],
        preset: Annotated[str, typer.Option("--preset", help="Gait pattern: normal, crouch, stiff_knee or equinus.")] = "normal",
        seed: Annotated[int, typer.Option("--seed", help="Random seed of the measurement effects.")] = 0,
        speed: Annotated[Optional[float], typer.Option("--speed", help="Walking speed, m/s (default: the preset's).")] = None,
        cadence: Annotated[Optional[float], typer.Option("--cadence", help="Cadence, steps/min (default: from the speed).")] = None,
        asymmetry: Annotated[float, typer.Option("--asymmetry", help="Left sagittal excursions reduced by this fraction.")] = 0.0,
        treadmill: Annotated[bool, typer.Option("--treadmill/--overground", help="A 60 s dual-belt treadmill trial, "
                                                "or overground walks over three force plates.")] = False,
        walks: Annotated[int, typer.Option("--walks", help="Number of overground walking trials.")] = 2,
        duration: Annotated[Optional[float], typer.Option("--duration", help="Walking trial length, s "
                                                          "(default 4 overground, 60 treadmill).")] = None,
        functional: Annotated[bool, typer.Option("--functional/--no-functional",
                                                 help="Write the hip star-arc and knee flexion trials.")] = True,
        height: Annotated[float, typer.Option("--height", help="Stature, m.")] = 1.75,
        mass: Annotated[float, typer.Option("--mass", help="Body mass, kg.")] = 72.0,
        sex: Annotated[str, typer.Option("--sex", help="male or female.")] = "male",
        clean: Annotated[bool, typer.Option("--clean", help="No measurement effect at all (noise, artefact, gaps, "
                                            "placement, plate noise; medial markers kept).")] = False,
        quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Simulate a session: C3D trials, session.toml and TRIAL.truth.npz ground truth."""
        from gaittool.simulate.effects import Effects
        from gaittool.simulate.session import SessionSpec, simulate_session

        show = Output(quiet, verbose)
        spec = SessionSpec(preset=preset, seed=seed, speed=speed, cadence=cadence, asymmetry=asymmetry,
                           treadmill=treadmill, n_walks=walks, functional=functional, height=height, mass=mass,
                           sex=sex, effects=Effects.none() if clean else Effects(),
                           **({"treadmill_duration": duration} if treadmill and duration else {}),
                           **({"walk_duration": duration} if not treadmill and duration else {}))
        summary = simulate_session(outdir, spec)
        show.say(f"{summary['folder']}: {len(summary['trials'])} trials ({', '.join(summary['trials'])}); "
                   f"{spec.preset} gait at {summary['speed']:.2f} m/s, stride {summary['stride_time']:.3f} s")

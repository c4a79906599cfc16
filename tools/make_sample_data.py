"""Regenerate the bundled sample sessions: ``python tools/make_sample_data.py [OUTDIR]``.

Writes ``OUTDIR/overground`` (static, functional hip and knee trials, two walks over three
force plates) and ``OUTDIR/treadmill`` (static and a 60 s dual-belt treadmill walk), normal
gait, seed 2026, all measurement effects on. OUTDIR defaults to the repository's
``sample_data``. ``tests/simulate/test_sample_data.py`` regenerates them and compares.
"""
from __future__ import annotations

import sys
from pathlib import Path

from gaittool.simulate.session import SessionSpec, simulate_session

SEED = 2026
SPECS = {
    "overground": SessionSpec(preset="normal", seed=SEED, treadmill=False, n_walks=2, functional=True),
    "treadmill": SessionSpec(preset="normal", seed=SEED + 1, treadmill=True, functional=False, treadmill_duration=60.0),
}


def make(outdir: Path) -> list[Path]:
    """Write both sample sessions below ``outdir``; return their folders."""
    folders = []
    for name, spec in SPECS.items():
        folders.append(Path(simulate_session(outdir / name, spec)["folder"]))
    return folders


if __name__ == "__main__":
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "sample_data"
    for f in make(root):
        print(f)

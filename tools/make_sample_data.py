"""Regenerate the bundled sample sessions: ``python tools/make_sample_data.py [OUTDIR]``.

``python tools/make_sample_data.py --check SESSION...`` checks, after ``gaittool report SESSION``
(on a copy), every valid kinetic cycle against the normal adult ranges of
``gaittool/simulate/normal_ranges.py`` and prints the count outside them per feature, then the
fraction of the cycle where the mean of the valid cycles of each side lies inside the report's
default normative band (mean +- 1 SD) for the sagittal channels (issue 18) and foot progression, with
the runs of the cycle outside it.
It reads any reported session, a real recording too.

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


#: curves key of normal_ranges -> (report channel kind, base name)
CHANNELS = {"hip_moment": ("moment", "HipFlex"), "knee_moment": ("moment", "KneeFlex"),
            "ankle_moment": ("moment", "AnkleFlex"), "hip_power": ("power", "HipFlex"),
            "knee_power": ("power", "KneeFlex"), "ankle_power": ("power", "AnkleFlex"),
            "fz": ("grf", "Vertical"), "fx": ("grf", "AnteriorPosterior")}


#: channels of the report's band check (issue 18: the sagittal ones; fp9: foot progression, in-toeing +):
#: (report channel kind, base name)
BAND_CHANNELS = [("angle", "PelvicTilt"), ("angle", "HipFlex"), ("angle", "KneeFlex"), ("angle", "AnkleFlex"),
                 ("angle", "FootProgress"),
                 ("moment", "HipFlex"), ("moment", "KneeFlex"), ("moment", "AnkleFlex"),
                 ("power", "HipFlex"), ("power", "KneeFlex"), ("power", "AnkleFlex")]


def band_z(results: list, normative) -> dict:
    """(kind, base, side) -> (101,) z = (mean of the side's valid cycles - normative mean) / normative SD: inside
    the band the report draws (mean +- 1 SD) where |z| <= 1."""
    import numpy as np

    from gaittool.report.content import side_curves

    out = {}
    for kind, base in BAND_CHANNELS:
        nc = normative.curves.get(f"{kind}:{base}")
        for side in "LR":
            sc = side_curves(results, kind, base, side)
            if nc is not None and sc is not None:
                out[kind, base, side] = (np.nanmean(sc.cycles, axis=0) - nc.mean) / nc.sd
    return out


def outside_runs(z) -> str:
    """The runs of samples with |z| > 1, as "first-last % (largest z)", e.g. "4-9 % (-1.9)"."""
    import numpy as np

    runs, i = [], 0
    while i < len(z):
        if abs(z[i]) > 1.0:
            j = i
            while j < len(z) and abs(z[j]) > 1.0:
                j += 1
            runs.append(f"{i}-{j - 1} % ({z[i + int(np.argmax(np.abs(z[i:j])))]:+.1f})")
            i = j
        else:
            i += 1
    return ", ".join(runs)


def check(session: Path) -> None:
    """Print, for a reported session, the valid kinetic cycles outside the normal ranges per feature,
    and each feature's median and range."""
    import numpy as np

    from gaittool.report.content import side_curves
    from gaittool.results.store import read_results
    from gaittool.simulate.normal_ranges import FEATURES

    results = [read_results(p) for p in sorted((session / "gaittool").glob("*.mox"))]
    values = {name: [] for name in FEATURES}
    n_cycles = n_outside = 0
    for side in "LR":
        curves = {key: side_curves(results, kind, base, side).cycles for key, (kind, base) in CHANNELS.items()}
        for i in range(len(curves["fz"])):
            one = {key: c[i] for key, c in curves.items()}
            row = {name: float(fn(one)) for name, (fn, lo, hi) in FEATURES.items()}
            for name, v in row.items():
                values[name].append(v)
            n_cycles += 1
            n_outside += any(not lo <= row[name] <= hi for name, (_, lo, hi) in FEATURES.items())
    print(f"{session}: {n_cycles} valid kinetic cycles, {n_outside} with a feature outside its range")
    for name, (_, lo, hi) in FEATURES.items():
        v = np.array(values[name])
        out = int(np.sum(~((v >= lo) & (v <= hi))))
        print(f"  {name} [{lo:g}, {hi:g}]: median {np.nanmedian(v):.2f}, {np.nanmin(v):.2f} to {np.nanmax(v):.2f}, "
              f"{out} outside")
    from gaittool.gait.normative import load_default

    norm = load_default()
    zs = band_z(results, norm)
    print(f"  mean curve inside {norm.name} mean +- 1 SD (fraction of the cycle, left / right;"
          " then the runs of the cycle outside it, z at the farthest sample):")
    for kind, base in BAND_CHANNELS:
        z = {side: zs[kind, base, side] for side in "LR" if (kind, base, side) in zs}
        row = " / ".join(f"{np.mean(np.abs(z[side]) <= 1.0):.2f}" if side in z else "-" for side in "LR")
        runs = "; ".join(f"{side} {r}" for side, v in z.items() if (r := outside_runs(v)))
        print(f"    {kind} {base}: {row}" + (f"  [{runs}]" if runs else ""))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--check"]:
        for s in sys.argv[2:]:
            check(Path(s))
        sys.exit(0)
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "sample_data"
    for f in make(root):
        print(f)

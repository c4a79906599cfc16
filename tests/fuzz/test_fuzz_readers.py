"""Truncations and byte flips of C3D, TRC (+ .mot) and D-Flow files, each read in a forked child
under a 300 MB address-space headroom and a CPU limit (tests/fuzz/harness.py).

Every case must end as a clear error (a GaitError whose sentence names the file) or as a valid
trial (markers within 100 m); a crash, a runaway or a silent wrong trial fails the test, naming
the case. The generated files always run; the real recordings in ../shared/data run where present.
Set ``GAITTOOL_FUZZ_REPORT=1`` to print the counts by outcome.
"""
from __future__ import annotations

import os
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from gaittool.io.read import read_trial
from tests.conftest import SHARED_DATA
from tests.fuzz import generate
from tests.fuzz.harness import run_case

OUTCOMES: Counter = Counter()
"""Counts by outcome over every case run in this session (printed with GAITTOOL_FUZZ_REPORT=1)."""


def _c3d_regions(data: bytes) -> tuple[int, int]:
    """(end of the header + parameter section, file size) of a C3D's bytes."""
    start = (data[0] - 1) * 512
    return start + data[start + 2] * 512 if len(data) > start + 2 else 512, len(data)


def cases(data: bytes, *, seed: int, n_cuts: int, n_flips: int, c3d: bool, cuts=()) -> list[tuple[str, bytes]]:
    """Truncations at ``n_cuts`` seeded offsets (plus ``cuts``, plus for a C3D 9 of the block boundaries of
    its header and parameters) and ``n_flips`` single-byte XOR flips (for a C3D two thirds of them in the
    header and parameters, where the counts live)."""
    rng = np.random.default_rng(seed)
    n = len(data)
    offsets = set(int(o) for o in rng.integers(1, n, n_cuts)) | {int(c) for c in cuts if 0 < c < n}
    flips = []
    if c3d:
        params_end, _ = _c3d_regions(data)
        bounds = sorted({k * 512 + d for k in range(1, params_end // 512 + 1) for d in (-1, 0, 4)} & set(range(1, n)))
        offsets |= {int(b) for b in rng.choice(bounds, min(len(bounds), 9), replace=False)}
        k = 2 * n_flips // 3
        flips = [int(p) for p in rng.integers(0, params_end, k)] + [int(p) for p in rng.integers(params_end, n, n_flips - k)]
    else:
        flips = [int(p) for p in rng.integers(0, n, n_flips)]
    out = [(f"cut{o}", data[:o]) for o in sorted(offsets)]
    for p in flips:
        b = bytearray(data)
        b[p] ^= int(rng.integers(1, 256))
        out.append((f"flip{p}", bytes(b)))
    return out


def _sweep(tmp_path: Path, name: str, variants, *, beside: dict[str, bytes] | None = None,
           read: str | None = None) -> list[str]:
    """Write each variant as ``tmp_path/LABEL/name`` (with ``beside`` files next to it), read it (or the
    file ``read`` beside it) in a limited child, count the outcome; return the failures."""
    bad = []
    for label, data in variants:
        folder = tmp_path / label
        folder.mkdir()
        for other, content in (beside or {}).items():
            (folder / other).write_bytes(content)
        (folder / name).write_bytes(data)
        outcome, detail = run_case(read_trial, folder / (read or name), names=(name,))
        OUTCOMES[outcome] += 1
        if outcome not in ("error", "valid"):
            bad.append(f"{name} {label}: {outcome}: {detail}")
        shutil.rmtree(folder)
    return bad


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    if os.environ.get("GAITTOOL_FUZZ_REPORT"):
        print(f"\nfuzz outcomes: {dict(OUTCOMES)}")


# --------------------------------------------------------------------------------- generated files
def test_generated_c3d(tmp_path):
    data = generate.write_c3d_file(tmp_path / "g.c3d").read_bytes()
    assert _sweep(tmp_path, "walk.c3d", cases(data, seed=1, n_cuts=20, n_flips=40, c3d=True)) == []


def test_generated_trc(tmp_path):
    data = generate.write_trc_file(tmp_path / "g.trc").read_bytes()
    assert _sweep(tmp_path, "walk.trc", cases(data, seed=2, n_cuts=15, n_flips=25, c3d=False)) == []


def test_generated_mot_beside_a_trc(tmp_path):
    trc = generate.write_trc_file(tmp_path / "walk.trc").read_bytes()
    data = generate.write_mot_file(tmp_path / "g.mot").read_bytes()
    variants = cases(data, seed=3, n_cuts=10, n_flips=20, c3d=False)
    # the .mot is read through its TRC (read_trial finds NAME_grf.mot beside NAME.trc)
    assert _sweep(tmp_path, "walk_grf.mot", variants, beside={"walk.trc": trc}, read="walk.trc") == []


def test_generated_dflow(tmp_path):
    data = generate.write_dflow_file(tmp_path / "g.txt").read_bytes()
    assert _sweep(tmp_path, "mocap.txt", cases(data, seed=4, n_cuts=15, n_flips=25, c3d=False)) == []


# --------------------------------------------------------------------------------- real recordings
REAL_C3D = {  # file -> (offsets issue 16 found to run away in memory, random cuts, flips); 2 MB files get fewer
    ("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d"): ((612,), 5, 10),
    ("cadop-pyCGM", "Movement_trial.c3d"): ((20083, 24656, 27815), 3, 5),
    ("fukuchi-wbds", "WBDS01walkT01.c3d"): ((4058, 5116), 3, 6),
    ("fukuchi-wbds", "WBDS01static1.c3d"): ((), 6, 12),
}


@pytest.mark.parametrize("parts", list(REAL_C3D), ids=lambda p: p[1])
def test_real_c3d(tmp_path, parts):
    path = SHARED_DATA.joinpath(*parts)
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    cuts, n_cuts, n_flips = REAL_C3D[parts]
    variants = cases(path.read_bytes(), seed=len(parts[1]), n_cuts=n_cuts, n_flips=n_flips, c3d=True, cuts=cuts)
    assert _sweep(tmp_path, parts[1], variants) == []


REAL_TEXT = [("opensim", "opensim-models", "Pipelines", "Gait2392_Simbody", "subject01_walk1.trc"),
             ("csu-hmc-gaitanalysistoolkit", "rawdata.txt")]


@pytest.mark.parametrize("parts", REAL_TEXT, ids=lambda p: p[-1])
def test_real_text(tmp_path, parts):
    path = SHARED_DATA.joinpath(*parts)
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    data = path.read_bytes()
    assert _sweep(tmp_path, parts[-1], cases(data, seed=5, n_cuts=8, n_flips=12, c3d=False)) == []

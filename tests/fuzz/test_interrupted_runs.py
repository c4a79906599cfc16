"""What held in issue 16, kept: kill -9 during a solve leaves no partial result file, and two
concurrent solves of one session keep every output well-formed (atomic writes, gaittool/io/atomic.py).
(A batch going past a corrupt session is tests/test_batch.py::test_corrupt_session_and_second_run.)"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def _solve(folder: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "gaittool", "solve", "--force", str(folder)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _check_outputs(out: Path) -> list[str]:
    """Every output under its final name is complete: .mox parse as XML, .json load, .npz open."""
    names = []
    for f in sorted(out.iterdir()):
        if f.name.startswith("."):  # an atomic write's temporary file, never a final name
            continue
        if f.suffix == ".mox":
            ET.parse(f)
        elif f.suffix == ".json":
            json.loads(f.read_text())
        elif f.suffix == ".npz":
            with np.load(f) as z:
                list(z.keys())
        names.append(f.name)
    return names


def test_kill_during_solve_and_concurrent_solves_leave_well_formed_outputs(tmp_path):
    from gaittool.cli import main

    folder = tmp_path / "overground"
    shutil.copytree(REPO / "sample_data" / "overground", folder)
    assert main(["calibrate", str(folder)]) == 0
    out = folder / "gaittool"
    before = _check_outputs(out)

    start = time.monotonic()
    alone = _solve(folder)
    alone.communicate(timeout=600)
    alone_s = time.monotonic() - start    # one solve alone; three at once on this machine take longer each

    killed = _solve(folder)
    a, b = _solve(folder), _solve(folder)
    rng = np.random.default_rng(16)
    time.sleep(float(rng.uniform(0.5, 0.8)) * alone_s)    # inside the killed solve's run, past its start-up
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    assert killed.returncode == -signal.SIGKILL
    for p in (a, b):
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    after = _check_outputs(out)
    assert set(before) <= set(after)
    assert {"walk01.mox", "walk02.mox", "walk01.gaittool.json", "walk02.gaittool.json"} <= set(after)

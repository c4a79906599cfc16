"""`gaittool batch ROOT --scheduler tcp://...`: sessions as tasks on a Dask cluster (a LocalCluster
with two worker processes here); results identical to a local batch, the broken session reported."""
from __future__ import annotations

import shutil
import warnings

import numpy as np
import pytest

from gaittool.batch import run_batch
from gaittool.cli import main
from gaittool.results.store import read_results
from gaittool.simulate.session import SessionSpec, simulate_session

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def roots(tmp_path_factory):
    """Two copies of a root: two good simulated sessions and one with a truncated walk."""
    base = tmp_path_factory.mktemp("dask")
    local = base / "local"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in (1, 2):
            simulate_session(local / f"p{k}", SessionSpec(seed=k, functional=False, n_walks=1))
    shutil.copytree(local / "p1", local / "p3broken")
    walk = local / "p3broken" / "walk01.c3d"
    walk.write_bytes(walk.read_bytes()[:2500])
    shutil.copytree(local, base / "cluster")
    return local, base / "cluster"


@pytest.fixture(scope="module")
def cluster():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as c:
            yield c


def test_cluster_batch_equals_local_batch_and_reports_the_broken_session(roots, cluster, capsys):
    local, remote = roots
    here = run_batch(local, jobs=1)
    rc = main(["batch", str(remote), "--scheduler", cluster.scheduler_address])
    assert rc == 1                                               # one session failed
    out = capsys.readouterr()
    assert "p3broken" in out.out + out.err
    there = run_batch(remote, scheduler=cluster.scheduler_address)  # second run: the good ones are up to date
    assert {o.status for o in there.outcomes if "broken" not in o.session} == {"skipped"}
    assert [o.status for o in here.outcomes] == ["done", "done", "failed"]
    for name in ("p1", "p2"):
        a = read_results(local / name / "gaittool" / "walk01.mox")
        b = read_results(remote / name / "gaittool" / "walk01.mox")
        assert a.channels.keys() == b.channels.keys()
        for label, ch in a.channels.items():
            np.testing.assert_array_equal(ch.data, b.channels[label].data, err_msg=label)
        assert len(list((remote / name / "gaittool").glob(f"*_{name}_report.pdf"))) == 1


def test_unreachable_scheduler_is_one_sentence(roots, capsys):
    local, _ = roots
    rc = main(["batch", str(local), "--force", "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot be reached" in err and "Traceback" not in err

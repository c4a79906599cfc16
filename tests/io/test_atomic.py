"""io/atomic.atomic_write_files: several files replaced as one, or not at all."""
from __future__ import annotations

import os

import pytest

from gaittool.io.atomic import atomic_write_files


def test_all_files_are_replaced(tmp_path):
    a, b = tmp_path / "a.bin", tmp_path / "b.json"
    a.write_bytes(b"old a")
    atomic_write_files([(a, b"new a"), (b, b"new b")])
    assert (a.read_bytes(), b.read_bytes()) == (b"new a", b"new b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.json"]   # no temp or backup left


def test_a_failed_second_rename_puts_the_first_file_back(tmp_path, monkeypatch):
    a, b = tmp_path / "a.bin", tmp_path / "b.json"
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    real_replace = os.replace

    def failing(src, dst):
        if str(dst) == str(b) and str(src).endswith(".tmp"):
            raise OSError("disk full")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_files([(a, b"new a"), (b, b"new b")])
    monkeypatch.setattr(os, "replace", real_replace)
    assert (a.read_bytes(), b.read_bytes()) == (b"old a", b"old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.json"]


def test_a_new_file_is_removed_when_the_pair_fails(tmp_path, monkeypatch):
    a, b = tmp_path / "a.bin", tmp_path / "b.json"
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda s, d: (_ for _ in ()).throw(OSError("denied")) if str(d) == str(b)
                        else real_replace(s, d))
    with pytest.raises(OSError, match="denied"):
        atomic_write_files([(a, b"new a"), (b, b"new b")])
    monkeypatch.setattr(os, "replace", real_replace)
    assert list(tmp_path.iterdir()) == []


def test_a_replaced_file_never_disappears_while_the_pair_is_written(tmp_path, monkeypatch):
    """The old files keep their names until the new ones take them (the backup is a second name), so a
    reader or a second run of the same session never finds one missing: moving them aside first made a
    concurrent solve's rename fail with FileNotFoundError (tests/fuzz/test_interrupted_runs.py)."""
    a, b = tmp_path / "a.mox", tmp_path / "b.json"
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    seen = []
    real_replace = os.replace

    def watching(src, dst):
        seen.append((a.exists(), b.exists()))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", watching)
    atomic_write_files([(a, b"new a"), (b, b"new b")])
    monkeypatch.setattr(os, "replace", real_replace)
    assert seen and all(x and y for x, y in seen)
    assert (a.read_bytes(), b.read_bytes()) == (b"new a", b"new b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mox", "b.json"]

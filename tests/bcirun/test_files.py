"""Writers never leave half-written files."""

from __future__ import annotations

import os
import stat

import pytest

from bcirun.files import atomic_write, atomic_write_text


def test_atomic_write_replaces_the_file(tmp_path):
    path = atomic_write_text(tmp_path / "sub" / "a.txt", "one")
    atomic_write_text(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in path.parent.iterdir()] == ["a.txt"]


def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "kept")

    def broken(p):
        p.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(path, broken)
    assert path.read_text() == "kept"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_new_file_gets_the_umask_mode_and_a_replaced_one_keeps_its_mode(tmp_path):
    """Not the 0600 of a temporary file: what ``open`` would give, or the old file's mode."""
    old = os.umask(0o022)
    try:
        new = atomic_write_text(tmp_path / "new.txt", "x")
        assert stat.S_IMODE(new.stat().st_mode) == 0o644
        os.chmod(new, 0o640)
        atomic_write_text(new, "y")
        assert stat.S_IMODE(new.stat().st_mode) == 0o640
    finally:
        os.umask(old)


def test_the_temporary_file_keeps_the_suffix(tmp_path):
    """Writers that pick a format by suffix (savefig, image writers) see the target's."""
    seen = []
    atomic_write(tmp_path / "fig.png", lambda p: (seen.append(p.suffix), p.write_bytes(b"")))
    assert seen == [".png"]

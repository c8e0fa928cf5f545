"""grainmech.atomic: whole files or none, with the permissions of an ordinary open()."""

from __future__ import annotations

import os
import stat

import pytest

from grainmech.atomic import atomic_write, atomic_write_text


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_file_mode_follows_the_umask_like_open(tmp_path, umask):
    # the reference is the standard library: what open(path, "w") gives under the same umask
    old = os.umask(umask)
    try:
        ref = tmp_path / "ref.txt"
        with open(ref, "w") as fh:
            fh.write("x")
        out = atomic_write_text(tmp_path / "out.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == stat.S_IMODE(ref.stat().st_mode) == 0o666 & ~umask


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = atomic_write_text(tmp_path / "a.txt", "old")

    def boom(fh):
        fh.write(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]

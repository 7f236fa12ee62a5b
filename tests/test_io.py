"""Output files: checked before work, written atomically, only ever regular files."""

from __future__ import annotations

import os
import stat

import pytest

from elregion.exceptions import InvalidOutputPath
from elregion.io import atomic_path, check_distinct_outputs, check_output_path, write_json


def test_a_new_file_is_written_atomically(tmp_path) -> None:
    path = tmp_path / "out.json"
    write_json(path, {"a": 1})
    assert path.read_text() == '{\n  "a": 1\n}\n'
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert path.read_text() == '{\n  "a": 1\n}\n'  # the old content stays
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]  # no temporary left


def test_an_existing_file_keeps_its_permissions(tmp_path) -> None:
    path = tmp_path / "secret.json"
    path.write_text("{}")
    os.chmod(path, 0o600)
    write_json(path, {"b": 2})
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    fresh = tmp_path / "fresh.json"
    write_json(fresh, {})
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o666 & ~umask


def test_a_link_is_followed_and_stays_a_link(tmp_path) -> None:
    target = tmp_path / "target.json"
    target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert check_output_path(link, what="--json") == target
    write_json(link, {"c": 3})
    assert link.is_symlink() and '"c": 3' in target.read_text()


@pytest.mark.parametrize("kind", ["fifo", "dangling", "folder"])
def test_what_is_not_a_regular_file_is_refused(tmp_path, kind) -> None:
    path = tmp_path / "x"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dangling":
        path.symlink_to(tmp_path / "nowhere")
    else:
        path.mkdir()
    with pytest.raises(InvalidOutputPath, match="not a regular file|is a folder"):
        check_output_path(path, what="--out")
    if kind == "fifo":
        with pytest.raises(InvalidOutputPath, match="not a regular file"), atomic_path(path):
            pass
        assert stat.S_ISFIFO(path.stat().st_mode)  # untouched


def test_a_device_is_refused() -> None:
    with pytest.raises(InvalidOutputPath, match="not a regular file"):
        check_output_path("/dev/null", what="--json")


def test_dash_means_stdout_only_where_stdout_makes_sense(tmp_path) -> None:
    assert check_output_path("-", what="--json") is None
    with pytest.raises(InvalidOutputPath, match="standard output"):
        check_output_path("-", what="--out", stdout=False)
    with pytest.raises(InvalidOutputPath, match="standard output"):
        check_output_path("-", what="--plots", directory=True)


def test_missing_folder_and_same_file_twice(tmp_path) -> None:
    with pytest.raises(InvalidOutputPath, match="does not exist"):
        check_output_path(tmp_path / "no" / "x.json", what="--json")
    with pytest.raises(InvalidOutputPath, match="same file as --out"):
        check_distinct_outputs({"--out": tmp_path / "a", "--json": str(tmp_path / "a")})
    check_distinct_outputs({"--out": tmp_path / "a", "--json": "-", "--html": None})

"""Files written for a user: atomic, and never silently replacing what the user wrote."""

from __future__ import annotations

from pathlib import Path

import pytest

import aeroftc
from aeroftc._io import write_atomic
from aeroftc.errors import AeroftcError, LoopError, ReconfigurationError


def test_existing_file_is_kept(tmp_path: Path) -> None:
    p = tmp_path / "mine.txt"
    p.write_text("user data")
    with pytest.raises(AeroftcError, match="file exists"):
        write_atomic(p, "new")
    assert p.read_text() == "user data"
    write_atomic(p, "new", overwrite=True)
    assert p.read_text() == "new"


def test_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    p = tmp_path / "fig.png"
    p.write_bytes(b"old")

    def boom(tmp: str) -> None:
        Path(tmp).write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(p, boom, overwrite=True)
    assert p.read_bytes() == b"old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["fig.png"]


def test_missing_folder_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(AeroftcError, match="does not exist"):
        write_atomic(tmp_path / "nope" / "a.csv", "x")


def test_library_writers_refuse_to_overwrite(tmp_path: Path) -> None:
    loop_file = tmp_path / "loop.toml"
    loop_file.write_text("mine")
    with pytest.raises(LoopError, match="file exists"):
        aeroftc.save_loop(aeroftc.lateral_example(), loop_file)
    assert loop_file.read_text() == "mine"
    aeroftc.save_loop(aeroftc.lateral_example(), loop_file, overwrite=True)
    assert aeroftc.load_loop(loop_file).channel_names == aeroftc.lateral_example().channel_names

    csv_file = tmp_path / "cov.csv"
    csv_file.write_text("mine")
    cov = aeroftc.coverage(aeroftc.airliner(), 1)
    with pytest.raises(ReconfigurationError, match="file exists"):
        cov.to_csv(csv_file)
    assert csv_file.read_text() == "mine"
    assert cov.to_csv(csv_file, overwrite=True) == csv_file.read_text()

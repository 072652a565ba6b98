"""``snake-taichi runs``: a table of run folders from their run.json alone."""

import json
import os
import sys
import types

import pytest

from snake_taichi.apps.cli import main
from snake_taichi.run.results import RunResult


def fake_run(folder, mtime: float, **data) -> None:
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps(data))
    os.utime(folder / "run.json", (mtime, mtime))


def test_runs_lists_each_folder_oldest_first(tmp_path, capsys) -> None:
    fake_run(tmp_path / "b", 2000.0, scene="sea_snake", status="ok", sim_time=4.0,
             mean_speed=0.01234, strouhal=2.5, wall_s=12.3)  # fmt: skip
    fake_run(tmp_path / "a", 1000.0, scene="dam_break", status="failed", sim_time=0.3, wall_s=5.0)
    fake_run(tmp_path / "sweep" / "f1", 3000.0, scene="sea_snake_hd", status="running",
             sim_time=0.0)  # fmt: skip
    (tmp_path / "not_a_run").mkdir()
    assert main(["runs", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["folder", "scene", "status", "t", "(s)", "U", "(m/s)", "St",
                                "wall", "(s)"]  # fmt: skip
    assert [ln.split() for ln in lines[1:]] == [
        ["a", "dam_break", "failed", "0.3", "-", "-", "5"],
        ["b", "sea_snake", "ok", "4", "0.01234", "2.5", "12"],
        ["sweep/f1", "sea_snake_hd", "running", "0", "-", "-", "-"],
    ]


def test_runs_of_a_missing_folder_is_one_line_exit_2(tmp_path, capsys) -> None:
    assert main(["runs", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no such folder" in err


def test_show_displays_the_video_and_plots(tmp_path, monkeypatch) -> None:
    fake_run(tmp_path / "r", 1.0, status="ok")
    for name in ("swim.mp4", "thrust.png", "diagnostics.png"):
        (tmp_path / "r" / name).write_bytes(b"x")
    shown = []
    display = types.ModuleType("IPython.display")
    display.Video = lambda path, **kw: ("video", path)
    display.Image = lambda filename: ("image", filename)
    display.display = shown.append
    monkeypatch.setitem(sys.modules, "IPython", types.ModuleType("IPython"))
    monkeypatch.setitem(sys.modules, "IPython.display", display)
    RunResult(tmp_path / "r").show()
    assert [kind for kind, _ in shown] == ["video", "image", "image"]
    monkeypatch.setitem(sys.modules, "IPython.display", None)  # IPython not installed
    with pytest.raises(ImportError, match="needs IPython"):
        RunResult(tmp_path / "r").show()

"""Runs that could end with exit 0 and a wrong answer, or trip over the tool's own defaults
(issue 42): each case on the path a user takes."""

import json
import shutil

import pytest

from cddr_mj.model.robot import library_file


@pytest.mark.parametrize("what", ["delete", "edit"])
def test_a_run_finishes_with_the_robot_it_began_with(what, tmp_path, monkeypatch, capsys):
    """The user's robot file deleted or edited while the run works: the runs, the figures in
    the worker processes and the copy all take the robot the run loaded."""
    from cddr_mj.cli.run import main
    from cddr_mj.pipeline import experiment

    mine = tmp_path / "mine.toml"
    shutil.copy(library_file("suspended4"), mine)
    original = mine.read_text()
    real = experiment.run_all

    def meanwhile(*a, **kw):
        out = real(*a, **kw)
        if what == "delete":
            mine.unlink()
        else:
            mine.write_text(original.replace("mass", "mass = 1.0\nbroken", 1))
        return out

    monkeypatch.setattr(experiment, "run_all", meanwhile)
    rc = main(["step", "--robot", str(mine), "--duration", "0.3", "--no-video", "--workers", "2",
               "--out", str(tmp_path / "runs")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    run = next((tmp_path / "runs").iterdir())
    assert not run.name.endswith(".failed") and list(run.glob("*.png"))
    assert (run / "robot" / "mine.toml").read_text() == original
    assert json.loads((run / "config.json").read_text())["robot_file"]["given"] == str(mine)

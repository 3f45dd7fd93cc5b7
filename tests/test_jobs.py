"""The worker pool that the video's chunks and the figures share."""

import os

import pytest

from cddr_mj.core.jobs import run_jobs


def _writer(path, i):
    def job():
        with open(path / f"{i}", "a") as f:
            f.write(f"{os.getpid()}\n")
    return job


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_every_job_runs_exactly_once(tmp_path, workers):
    here = []
    run_jobs([_writer(tmp_path, i) for i in range(9)], workers, here=[lambda: here.append(os.getpid())])
    lines = {p.name: p.read_text().splitlines() for p in tmp_path.iterdir()}
    assert sorted(lines, key=int) == [str(i) for i in range(9)]
    assert all(len(v) == 1 for v in lines.values())
    assert here == [os.getpid()]  # `here` jobs run in this process
    pids = {v[0] for v in lines.values()}
    if workers == 1:
        assert pids == {str(os.getpid())}
    else:
        assert str(os.getpid()) not in pids and 1 <= len(pids) <= workers


def test_finish_runs_in_every_process_and_a_failed_job_fails_the_whole(tmp_path):
    def boom():
        raise ValueError("broken job")

    with pytest.raises(RuntimeError, match="a chunk failed in a worker process: ValueError: broken job") as info:
        run_jobs([_writer(tmp_path, 0), boom, _writer(tmp_path, 1)], 2, what="a chunk",
                 finish=[_writer(tmp_path, "finish")])
    assert len((tmp_path / "finish").read_text().splitlines()) == 2  # each worker closed what it held
    assert "in boom" in "".join(getattr(info.value, "__notes__", []))  # the worker's traceback travels along
    with pytest.raises(ValueError, match="broken job"):  # in this process: the job's own exception
        run_jobs([boom], 1)


def test_renderers_stay_in_a_process_that_has_gl(monkeypatch):
    import cddr_mj.outputs.rendering as rendering
    from cddr_mj.outputs.video import gl_jobs

    a, b = object(), object()
    monkeypatch.setattr(rendering, "_GL_USED", False)
    if rendering.gl_in_process():  # llvmpipe threads from an earlier test in this process
        assert gl_jobs([a], [b]) == {"jobs": [b], "here": [a]}
    else:
        assert gl_jobs([a], [b]) == {"jobs": [a, b], "here": []}
    monkeypatch.setattr(rendering, "_GL_USED", True)
    assert gl_jobs([a], [b]) == {"jobs": [b], "here": [a]}


def test_bench_cli_loads_and_refuses_an_unknown_bench(capsys):
    # the benchmarks are not timed in the suite (shared machines), but they must load
    from cddr_mj.studies import bench
    assert bench.main(["nonsense"]) == 2
    assert "unknown bench 'nonsense'" in capsys.readouterr().err
    assert {"physics", "fuzzy", "video", "pipeline", "study", "memory"} <= set(bench.BENCHES)


def test_the_physical_plants_runs_go_first_and_the_order_changes_no_number():
    """run_order: the costly physical runs are taken first (so that two cores finish
    together), each plant's runs in the controllers' order; the metrics are those of the
    runs in any order."""
    from cddr_mj.pipeline import api
    from cddr_mj.pipeline.experiment import run_all, run_order

    cfg = api.config("square", duration=3.0, video=False, figures=False)
    assert run_order(cfg) == [("physics", c) for c in cfg.controller_names] + \
        [("kinematic", c) for c in cfg.controller_names]
    assert run_all(cfg, workers=2).metrics_json() == run_all(cfg, workers=1).metrics_json()


@pytest.mark.parametrize("workers", [1, 2])
def test_the_figures_that_need_no_record_are_drawn_while_the_runs_go_on(tmp_path, workers):
    """figures_to: the workspace map and the fuzzy controller's figures (they need no
    record) are written during run_all, the same bytes as the figure jobs draw them
    afterwards, and the figure jobs with record_free=False leave them out."""
    from cddr_mj.pipeline import api
    from cddr_mj.outputs.plots import figure_jobs, record_free_figures
    from cddr_mj.pipeline.experiment import run_all

    cfg = api.config("square", duration=2.0, video=False, controllers=("pi", "fuzzy_smc"))
    early, late = tmp_path / "early", tmp_path / "late"
    early.mkdir()
    late.mkdir()
    res = run_all(cfg, workers=workers, figures_to=early)
    names = ["fuzzy_membership.png", "fuzzy_surface.npz", "fuzzy_surface_3d.png", "fuzzy_surface_heatmap.png",
             "workspace.npz", "workspace.png"]
    assert sorted(p.name for p in early.iterdir()) == names
    for job in figure_jobs(res, late):
        job()
    for n in names:
        assert (early / n).read_bytes() == (late / n).read_bytes(), n
    again = tmp_path / "again"
    again.mkdir()
    for job in figure_jobs(res, again, record_free=False):  # what write_outputs then draws: not these again
        job()
    assert not set(names) & {p.name for p in again.iterdir()} and "xy_path.png" in {p.name for p in again.iterdir()}
    kinematic = api.config("square", duration=2.0, video=False, plants=("kinematic",))
    assert "workspace" not in record_free_figures(kinematic)  # no plant of it records tensions: no map, as before

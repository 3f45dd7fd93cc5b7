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

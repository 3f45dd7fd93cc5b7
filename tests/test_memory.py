"""What keeps a run's memory flat in its length: the records moved into a shared file
mapping before the figures and the video are forked off (core.spill), and imports that let
go of their caller's frames (core.lazy.load)."""

import mmap
import subprocess
import sys
import textwrap
import weakref

import numpy as np
import pytest

from cddr_mj.core.lazy import LazyModule, load
from cddr_mj.core.spill import SMALLEST, to_file, release
from cddr_mj.model.record import on_disk


def _root(a):
    while isinstance(a, np.ndarray) and a.base is not None:
        a = a.base
    return a.obj if isinstance(a, memoryview) else a


def test_arrays_on_file_equal_the_originals_bit_for_bit_and_are_read_only():
    rng = np.random.default_rng(1)
    big = [rng.normal(size=(20001, 3)), rng.normal(size=(9000, 4)).astype(np.float32)[:, ::2],  # not contiguous
           rng.integers(0, 9, size=70000), rng.normal(size=100000) > 0, np.array([np.nan, -0.0, np.inf] * 10000)]
    small = np.arange(5.0)
    got = to_file([*big, small, None])
    assert got[-2] is small and got[-1] is None  # a small array (and a non-array) stays as it is
    for a, b in zip(big, got):
        assert type(b) is np.ndarray and b.dtype == a.dtype and b.shape == a.shape
        assert a.tobytes() == b.tobytes()  # NaN, -0.0 and inf too
        assert not b.flags.writeable and isinstance(_root(b), mmap.mmap)
        with pytest.raises(ValueError):
            b[0] = 1
    assert to_file([small]) == [small] and to_file([]) == []
    assert big[0].nbytes >= SMALLEST


def test_the_file_has_no_name_and_the_mapping_is_shared(tmp_path):
    got = to_file([np.ones(100000)], tmp_path)
    assert list(tmp_path.iterdir()) == []  # unlinked at once: nothing left behind, even by a killed run
    addr = got[0].__array_interface__["data"][0]
    with open("/proc/self/maps") as f:
        maps = [line.split() for line in f]
    maps = [m for m in maps if int(m[0].split("-")[0], 16) <= addr < int(m[0].split("-")[1], 16)]
    assert len(maps) == 1 and maps[0][-1] == "(deleted)" and maps[0][1] == "r--s"  # shared: a fork copies no page table
    release()  # a collection and the heap's free pages handed back: no error where glibc has malloc_trim


def test_records_on_disk_keep_their_numbers_and_the_cached_error(tmp_path):
    from cddr_mj.pipeline import api
    from cddr_mj.sim.simulation import simulate

    cfg = api.config("square", duration=8.0, video=False, figures=False)  # dense arrays over SMALLEST
    rec = simulate(cfg, "pi", "physics")
    err = rec.error_dense  # computed once, cached
    out = on_disk({"physics": {"pi": rec}}, tmp_path)["physics"]["pi"]
    assert out is not rec and out.controller == "pi" and out.infeasible_samples == rec.infeasible_samples
    for name in ("t_dense", "position_dense", "tension_dense", "t", "position"):
        assert np.array_equal(getattr(out, name), getattr(rec, name))
    assert isinstance(_root(out.position_dense), mmap.mmap)
    assert "error_dense" in vars(out) and isinstance(_root(out.error_dense), mmap.mmap)
    assert np.array_equal(out.error_dense, err)


def test_a_lazy_import_drops_the_tracebacks_its_modules_keep(tmp_path, monkeypatch):
    """A module that keeps an exception caught while loading (as PyOpenGL keeps its
    ImportError) would keep the importing frames alive; load() lets them go."""
    (tmp_path / "keeps_an_error.py").write_text(textwrap.dedent("""
        try:
            import no_such_module_for_this_test
        except ImportError as err:
            KEPT = err
        """))
    monkeypatch.syspath_prepend(str(tmp_path))

    class Big:
        pass

    def caller():
        big = Big()  # a local of a frame above the import, as a run's futures were
        ref = weakref.ref(big)
        module = LazyModule("keeps_an_error")
        assert isinstance(module.KEPT, ImportError)
        return ref

    ref = caller()
    assert ref() is None  # the frame went with its locals
    mod = sys.modules["keeps_an_error"]
    assert mod.KEPT.__traceback__ is None and "no_such_module_for_this_test" in str(mod.KEPT)
    assert load("json").dumps([2]) == "[2]"


def test_a_run_lets_go_of_its_records(tmp_path):
    """run_all on two workers, MuJoCo loaded inside it for the first time: once the results
    are dropped, no record lives on (before, the pool's futures stayed pinned by PyOpenGL's
    kept traceback, and the main process held every record for its whole life)."""
    code = textwrap.dedent("""
        import gc, weakref
        from cddr_mj.pipeline import api
        from cddr_mj.pipeline.experiment import run_all
        cfg = api.config("square", duration=2.0, video=False, figures=False)
        res = run_all(cfg, workers=2)
        refs = [weakref.ref(r) for d in res.records.values() for r in d.values()]
        del res
        gc.collect()
        print(len(refs), sum(r() is not None for r in refs))
        """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["6", "0"]


def _file_rss_kib() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("RssFile:"))


def test_drop_pages_lets_go_of_what_was_read_and_keeps_the_numbers(tmp_path):
    """40 MB read from a spilled array count in this process's resident memory until
    drop_pages; after it they no longer do, and the array reads the same again."""
    from cddr_mj.core.spill import drop_pages

    a = np.random.default_rng(3).normal(size=5_000_000)
    [b] = to_file([a], tmp_path)
    drop_pages()
    before = _file_rss_kib()
    total = float(b.sum())  # every page read
    assert _file_rss_kib() - before > 30_000
    drop_pages()
    assert _file_rss_kib() - before < 2_000
    assert float(b.sum()) == total and b.tobytes() == a.tobytes()


def test_arrays_already_on_file_are_not_copied_again(tmp_path):
    """to_file returns an array that views one of its mappings as it is (on_disk after the
    runs moves only what the analysis added: the errors it cached)."""
    from cddr_mj.core.spill import _mapping

    [b] = to_file([np.ones(100_000)], tmp_path)
    assert _mapping(b) is not None and _mapping(b[::2].reshape(-1, 10)) is _mapping(b)  # views of views too
    assert _mapping(np.ones(100_000)) is None
    mm = mmap.mmap(-1, 1 << 20)  # a mapping that is not one of to_file's
    assert _mapping(np.frombuffer(mm, dtype=np.uint8)) is None
    got = to_file([b, np.zeros(100_000)], tmp_path)
    assert got[0] is b and _mapping(got[1]) not in (None, _mapping(b))


def test_run_all_spills_each_record_as_its_run_ends(tmp_path):
    """spill_to: every record's large arrays come back in to_file's mappings, on both paths
    (one worker, and the pool), with the same numbers as without."""
    from cddr_mj.core.spill import _mapping
    from cddr_mj.pipeline import api
    from cddr_mj.pipeline.experiment import run_all

    cfg = api.config("square", duration=8.0, video=False, figures=False)
    plain = run_all(cfg, workers=1)
    for workers in (1, 2):
        res = run_all(cfg, workers=workers, spill_to=tmp_path)
        assert res.metrics_json() == plain.metrics_json()
        for p, d in res.records.items():
            for c, r in d.items():
                assert _mapping(r.position_dense) is not None and _mapping(r.lengths_dense) is not None, (p, c)
                assert np.array_equal(r.position_dense, plain.records[p][c].position_dense)
    assert list(tmp_path.iterdir()) == []  # unlinked files only


def test_figures_keep_copies_not_views_of_records_on_disk(tmp_path):
    """A figure's lines hold their own arrays (matplotlib copies what it is given), not views
    of the records on disk: what lets a builder drop each record's pages once it has plotted
    it, while the figure is drawn later."""
    from cddr_mj.core.spill import _mapping
    from cddr_mj.outputs import plots
    from cddr_mj.pipeline import api
    from cddr_mj.pipeline.experiment import run_all

    cfg = api.config("square", duration=8.0, video=False)
    res = run_all(cfg, workers=1, spill_to=tmp_path)
    plt = plots.pyplot()
    figs = [plots.xy_paths(res, None, plt), plots.figure(res, "time"), plots.figure(res, "error"),
            plots.kin_vs_phys(res, None, plt)] + [plots.cables(res, None, plt)[0]]
    lines = [ln for f in figs for ax in f.axes for ln in ax.get_lines()]
    assert len(lines) > 20
    for ln in lines:
        for a in (ln.get_xdata(orig=True), ln.get_ydata(orig=True)):
            assert _mapping(np.asarray(a)) is None
    for f in figs:
        plt.close(f)

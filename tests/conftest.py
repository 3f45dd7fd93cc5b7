"""Test fixtures. MuJoCo reads MUJOCO_GL at its first import, so the GL backend is chosen
here, before any test imports it; a machine without GL still runs every test that needs
none, and the tests that do (the `requires_gl` fixture) fail with the reason."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from cddr_mj.outputs.rendering import GLUnavailable, select_backend

try:
    GL_BACKEND, GL_ERROR = select_backend(), None
except GLUnavailable as exc:
    GL_BACKEND, GL_ERROR = None, str(exc)


@pytest.fixture
def requires_gl():
    """The rendering tests need a GL backend. Without one they fail, naming the packages to
    install; CDDR_ALLOW_NO_GL=1 turns that into a skip on a machine that cannot render."""
    if GL_ERROR is not None:
        if os.environ.get("CDDR_ALLOW_NO_GL") == "1":
            pytest.skip(f"no GL: {GL_ERROR}")
        pytest.fail(f"no GL backend: {GL_ERROR}")
    return GL_BACKEND


@pytest.fixture
def clean_registry():
    """Forget the user classes a test registers (they have no Params, which other tests
    expect of every registered controller)."""
    from cddr_mj.core.registry import controllers as reg

    entries, specs = dict(reg._entries), dict(reg._specs)
    yield
    reg._entries.clear()
    reg._entries.update(entries)
    reg._specs.clear()
    reg._specs.update(specs)


def needs(what: str, present: bool, why: str) -> None:
    """A test's system requirement (GL, a system ffmpeg, a browser): missing, it fails naming
    what to install; with CDDR_ALLOW_NO_GL=1 (a machine with pip alone) it is skipped, saying why."""
    if present:
        return
    if os.environ.get("CDDR_ALLOW_NO_GL") == "1":
        pytest.skip(f"no {what}: {why}")
    pytest.fail(f"no {what}: {why}")


def pytest_collection_modifyitems(config, items):
    """Under mutmut (`./dev mutate`) a mutant's tests run fastest first, by the durations of
    mutmut's own stats pass: the run stops at the first failure, so a killed mutant costs
    its quickest killing test, not a random one; each test may take 20 times its clean
    duration plus a minute (fixtures included) before it counts as a hang.
    CDDR_MUTANT_BUDGET_S=B keeps only the fastest tests up to B seconds of clean time: a
    mutant only a slower test would kill then counts as survived (the score is a lower
    bound). Ordinary runs are left as they are."""
    if "__mutmut_" not in os.environ.get("MUTANT_UNDER_TEST", ""):
        return
    try:
        durations = json.loads(Path("mutmut-stats.json").read_text())["duration_by_test"]
    except (OSError, ValueError, KeyError):
        return
    items.sort(key=lambda item: durations.get(item.nodeid, float("inf")))
    budget = float(os.environ.get("CDDR_MUTANT_BUDGET_S", "inf"))
    if budget < float("inf"):  # only the fastest tests, up to `budget` seconds of their clean run
        spent = np.cumsum([durations.get(item.nodeid, float("inf")) for item in items])
        kept = max(1, int(np.searchsorted(spent, budget, side="right")))
        config.hook.pytest_deselected(items=items[kept:])
        del items[kept:]
    for item in items:  # a mutant that hangs a test is killed within a minute, not at 300 s
        if item.nodeid in durations:
            item.add_marker(pytest.mark.timeout(60.0 + 20.0 * durations[item.nodeid]))

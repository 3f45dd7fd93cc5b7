"""The libraries that load at their first use rather than at `import cddr_mj`.

MuJoCo reads MUJOCO_GL once, at its import, so it must not load before a command has
chosen its GL backend (`outputs.rendering.select_backend`); the others cost an import time
that every command would pay (seconds on this 2-core VM, `python -X importtime`: pandas
0.75, scipy.stats 0.75, scipy.integrate 0.60, scipy.optimize 0.44, scikit-fuzzy 0.38,
MuJoCo 0.26 + rollout 0.22, pyarrow.parquet 0.17), where `python -m cddr_mj.run --help`
takes 0.23 s in all.

A module here is a stand-in: reading an attribute imports the module (once; afterwards one
dictionary lookup) and returns the module's attribute, so `mujoco.MjModel`, `pd.DataFrame`
read as usual and a test's monkeypatch of the real module is seen.

An import here lets go of the caller's frames: a library that keeps an exception it caught
while loading (PyOpenGL keeps its ImportError for the missing OpenGL_accelerate) keeps, by
that exception's traceback, every frame above the import alive with their locals. MuJoCo
loads first inside a run's call stack, where that pinned the pool's finished futures: the
main process held every run's record for its whole life (78 MB of a default square)."""

from __future__ import annotations

import importlib
import sys


def load(name: str):
    """importlib.import_module(name), then the tracebacks of the exceptions that the modules
    it loaded keep in their globals dropped (the exceptions stay, their frames go)."""
    before = set(sys.modules)
    module = importlib.import_module(name)
    for new in set(sys.modules) - before:
        for value in list(getattr(sys.modules.get(new), "__dict__", {}).values()):
            if isinstance(value, BaseException):
                value.__traceback__ = None
    return module


class LazyModule:
    """A module imported when an attribute of it is first read."""

    __slots__ = ("_name",)

    def __init__(self, name: str):
        object.__setattr__(self, "_name", name)

    def __getattr__(self, attr: str):
        module = sys.modules.get(self._name) or load(self._name)
        return getattr(module, attr)

    def __setattr__(self, attr: str, value) -> None:
        raise AttributeError(f"set {attr} on the module {self._name} itself, not on its lazy stand-in")

    def __repr__(self) -> str:
        state = "loaded" if self._name in sys.modules else "not loaded yet"
        return f"<lazy module {self._name} ({state})>"


mujoco = LazyModule("mujoco")
rollout = LazyModule("mujoco.rollout")
mujoco_batch = LazyModule("mujoco.batch")
mujoco_viewer = LazyModule("mujoco.viewer")
gl_context = LazyModule("mujoco.rendering.classic.gl_context")
pandas = LazyModule("pandas")
parquet = LazyModule("pyarrow.parquet")
integrate = LazyModule("scipy.integrate")
optimize = LazyModule("scipy.optimize")
stats = LazyModule("scipy.stats")
linalg = LazyModule("scipy.linalg")
lapack = LazyModule("scipy.linalg.lapack")
skfuzzy = LazyModule("skfuzzy")
fuzzy_control = LazyModule("skfuzzy.control")

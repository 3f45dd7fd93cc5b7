"""`python -m cddr_mj.run`: the run command; it lives in cddr_mj.cli.run. Imported, this
module stays callable: `cddr_mj.run(...)` runs an experiment whichever of the two a user has."""

import sys
import types

from cddr_mj.cli.run import main
from cddr_mj.core.signals import finish
from cddr_mj.pipeline.api import run as _run


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return _run(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

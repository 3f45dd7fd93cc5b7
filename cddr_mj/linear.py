"""`cddr_mj.linear`: the linear analysis (closed_loop_poles, poles_table); it lives in `cddr_mj.analysis.linear`, and this name is that
module itself (an interface earlier releases spelled out)."""

import sys

from cddr_mj.analysis.linear import *  # noqa: F401,F403  (for readers and tools; the line below makes them one module)
import cddr_mj.analysis.linear as _module

sys.modules[__name__] = _module

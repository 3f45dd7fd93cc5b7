"""`cddr_mj.kinematics`: the paper's Eq. 1-6; it lives in `cddr_mj.model.kinematics`, and this name is that
module itself (an interface earlier releases spelled out)."""

import sys

from cddr_mj.model.kinematics import *  # noqa: F401,F403  (for readers and tools; the line below makes them one module)
import cddr_mj.model.kinematics as _module

sys.modules[__name__] = _module

"""`cddr_mj.robot`: robot files and the maths of any robot (load_robot, Robot); it lives in `cddr_mj.model.robot`, and this name is that
module itself (an interface earlier releases spelled out)."""

import sys

from cddr_mj.model.robot import *  # noqa: F401,F403  (for readers and tools; the line below makes them one module)
import cddr_mj.model.robot as _module

sys.modules[__name__] = _module

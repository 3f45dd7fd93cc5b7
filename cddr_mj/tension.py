"""`cddr_mj.tension`: tension distribution (structure_matrix, distribute, closed_form, improved, min_norm, polygon); it lives in `cddr_mj.model.tension`, and this name is that
module itself (an interface earlier releases spelled out)."""

import sys

from cddr_mj.model.tension import *  # noqa: F401,F403  (for readers and tools; the line below makes them one module)
import cddr_mj.model.tension as _module

sys.modules[__name__] = _module

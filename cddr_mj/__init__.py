"""cddr_mj: cable-driven parallel robots in MuJoCo — the paper's planar 4-cable robot and
any robot file — with the PI, SMC and
Fuzzy-SMC position controllers of the paper on a kinematic-ideal and a physics plant,
and seams for your own controllers, references and plants (see cddr_mj.registry).

    import cddr_mj
    res = cddr_mj.simulate(cddr_mj.config("step", duration=10), "smc", "physics")
    results = cddr_mj.run(cddr_mj.config("square")); results.save("runs")
"""

from cddr_mj.core.version import __version__  # noqa: E402
from cddr_mj.outputs.rendering import default_backend as _default_backend  # noqa: E402

_default_backend()  # MUJOCO_GL before MuJoCo's first import: the API renders as the CLI does

from cddr_mj.pipeline.api import SimulationResult, config, load_run, run, simulate  # noqa: E402
from cddr_mj.analysis.inverse import inverse_dynamics  # noqa: E402
from cddr_mj.control.controllers import Controller, Observation  # noqa: E402
from cddr_mj.core.errors import ConfigError  # noqa: E402
from cddr_mj.core.registry import controllers, plants, references, register  # noqa: E402

__all__ = ["config", "simulate", "run", "load_run", "SimulationResult", "inverse_dynamics", "Controller", "Observation",
           "ConfigError",
           "controllers", "references", "plants", "register", "__version__"]

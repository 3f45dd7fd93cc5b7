"""What the paper (shared/paper.md) prints, as data: Tables 4 and 5, the Δ columns and
the ranking it reports. Table 1 is `fuzzy.RULE_TABLE`, Table 2 `PAPER_ANCHORS` (here),
Table 3 `controllers.TABLE3`."""

from __future__ import annotations

# Table 2 of the paper: motor (anchor) positions, metres, in the order A1..A4.
PAPER_ANCHORS: tuple[tuple[float, float], ...] = (
    (-0.35, -0.35),
    (0.35, -0.35),
    (0.35, 0.35),
    (-0.35, 0.35),
)
PAPER_CONTROLLERS = ("pi", "smc", "fuzzy_smc")
PAPER_TESTS = ("step", "square")
# Tables 4 and 5 as printed (X and Y rows are equal in the paper).
PAPER_ISE = {
    "step": {"pi": 0.0080, "smc": 0.0039, "fuzzy_smc": 0.0017},
    "square": {"pi": 0.0090, "smc": 0.0038, "fuzzy_smc": 0.0018},
}
PAPER_DELTA = {"step": (78.57, 129.89), "square": (78.57, 133.33)}
PAPER_RANKING = ("fuzzy_smc", "smc", "pi")  # lowest ISE first
# The tables' Δ columns (Eq. 26-27): (column, a, b), Δ = (a − b)/((a + b)/2)·100
DELTAS = (("Δ1 %", "smc", "fuzzy_smc"), ("Δ2 %", "pi", "fuzzy_smc"))

# The built-in robustness study (cddr_mj.study): the paper's claim that the SMC is robust,
# tested: the paper's controllers on both tests and both plants under
# model uncertainty that the controller does not know
ROBUSTNESS = {
    "name": "robustness",
    "scenarios": ["step", "square"],
    "controllers": ["pi", "smc", "fuzzy_smc"],
    "plants": ["kinematic", "physics"],
    "duration": 110.0,
    "samples": 200,
    "seed": 0,
    "uncertain": {
        "robot.anchor_error": {"dist": "normal", "std": 0.005},  # 5 mm per anchor coordinate
        "robot.mass": {"dist": "lognormal", "mean": 0.1, "sigma": 0.3, "low": 0.02, "high": 1.0},
        "robot.kv": {"dist": "uniform", "low": 50.0, "high": 200.0},
        "scenario.sensor_noise": {"dist": "uniform", "low": 0.0, "high": 0.001},
        "scenario.delay": {"dist": "uniform", "low": 0.0, "high": 1.999},  # 0 or 1 sample
        "push.force": {"dist": "uniform", "low": 0.0, "high": 5.0},
    },
}

"""What the paper (shared/paper.md) prints, as data: Tables 4 and 5, the Δ columns and
the ranking it reports. Table 1 is `fuzzy.RULE_TABLE`, Table 2 `config.PAPER_ANCHORS`,
Table 3 `controllers.TABLE3`."""

from __future__ import annotations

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

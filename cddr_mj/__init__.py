"""cddr_mj: a planar 4-cable direct-driven robot in MuJoCo, with the PI, SMC and
Fuzzy-SMC position controllers of shared/paper.md on a kinematic-ideal and a physics plant."""

__version__ = "0.1.0"

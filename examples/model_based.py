"""The comparison model-based control is for: the paper's PI, SMC and Fuzzy-SMC through the
torque drives' velocity loop against ctc, pdg and lqr commanding the tensions, on the same
torque-driven winches (the robot file's [winch] drive acting), for a quintic square and a
circle; with the model exact, and with its mass 20 % high (--mass-error). One Markdown table
per robot and model, in the units the field reports.

    python examples/model_based.py [--robots kntu,ipanema1] [--duration 20] [--mass-error 0.2] [--out runs]
"""

import argparse
from pathlib import Path

import cddr_mj
from cddr_mj.outputs.tables import tracking_table

RATE = ("pi", "smc", "fuzzy_smc")
MODEL = ("ctc", "pdg", "lqr")


def results(robot: str, scenario: str, duration: float, mass_error: float, workers: int):
    kw = dict(profile="quintic") if scenario == "square" else {}
    params = {c: {"mass_scale": 1.0 + mass_error} for c in MODEL} if mass_error else None
    cfg = cddr_mj.config(scenario, robot=robot, duration=duration, controllers=RATE + MODEL, plants=("physics",),
                         winch="torque", video=False, figures=False, params=params, **kw)
    return cddr_mj.run(cfg, workers=workers)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots", default="kntu,ipanema1")
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--mass-error", type=float, default=0.2, help="the model-based controllers' mass error (0: none)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=None, help="also save each run directory here")
    a = p.parse_args(argv)
    for robot in a.robots.split(","):
        for err in sorted({0.0, a.mass_error}):
            for scenario in ("square", "circle"):
                res = results(robot, scenario, a.duration, err, a.workers)
                what = "exact model" if not err else f"model mass {100 * err:+g} %"
                print(f"\n### {robot}, {'quintic square' if scenario == 'square' else 'circle'}, {a.duration:g} s, "
                      f"{what}\n")
                print(tracking_table(res.metrics["physics"]))
                if a.out is not None:
                    print(f"\nwrote {res.save(a.out, workers=a.workers)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

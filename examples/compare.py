"""Compare the super-twisting controller of examples/super_twisting.py with the paper's
three on the step and the square, kinematic and physics plants, from Python.

    python examples/compare.py [--duration 110] [--out runs]
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cddr_mj  # noqa: E402
from super_twisting import SuperTwisting  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=110.0)
    p.add_argument("--out", type=Path, default=None, help="also save each run directory here")
    a = p.parse_args(argv)
    tables = []
    for scenario in ("step", "square"):
        cfg = cddr_mj.config(scenario, duration=a.duration, controllers=("pi", "smc", "fuzzy_smc", SuperTwisting),
                             enabled=False, figures=False)
        results = cddr_mj.run(cfg, workers=2)
        frame = results.metrics_frame()[["plant", "controller", "ise_x", "ise_y", "iae_x", "rate_cmd_rms"]]
        frame.insert(0, "scenario", scenario)
        tables.append(frame)
        if a.out is not None:
            print(f"wrote {results.save(a.out)}")
    import pandas as pd

    table = pd.concat(tables, ignore_index=True)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.6f}"))
    best = table.loc[table.groupby(["scenario", "plant"])["ise_x"].idxmin()]
    for _, row in best.iterrows():
        print(f"lowest ISE x, {row['scenario']} on {row['plant']}: {cddr_mj.controllers.label(row['controller'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`python -m cddr_mj.report RUN_DIR...`: rebuild index.html (and, for a run, report.md
from its metrics.json) in a run, paper or study directory. The tables are
`cddr_mj.outputs.tables`'s."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cddr_mj.core import flags
from cddr_mj.model.config import RunConfig
from cddr_mj.core.errors import ConfigError
from cddr_mj.outputs.html import write_index
from cddr_mj.outputs.tables import run_report


def main(argv: list[str] | None = None) -> int:
    """python -m cddr_mj.report RUN_DIR: rebuild index.html (and a run's report.md) in place."""
    prog = "python -m cddr_mj.report"
    p = flags.Parser(prog=prog, description="Rebuild index.html (and, for a run, report.md from metrics.json) in a run, "
                   "paper or study directory.", epilog="exit codes: 0 done, 2 bad input")
    p.add_argument("run_dir", type=Path, nargs="+")
    try:
        a = p.parse_args(sys.argv[1:] if argv is None else argv)
        for d in a.run_dir:
            if not (d / "config.json").exists() and not (d / "spec.json").exists():
                raise ConfigError(f"{d} is not a run, paper or study directory (no config.json or spec.json)")
    except SystemExit as exc:
        return int(exc.code or 0)
    except ConfigError as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    for d in a.run_dir:
        m = d / "metrics.json"
        try:
            if m.exists() and not (d / "report.md").exists():
                doc = json.loads(m.read_text(encoding="utf-8"))
                if isinstance(doc, dict) and "runs" in doc:  # sorted keys: restore the config's order of plants, controllers

                    cfg = RunConfig.from_record(json.loads((d / "config.json").read_text(encoding="utf-8")), d)
                    runs = {p: {c: doc["runs"][p][c] for c in cfg.controller_names if c in doc["runs"][p]}
                            for p in cfg.plant_names if p in doc["runs"]}
                    comparisons = {tuple(k.split("_vs_")): {c: doc[k][c] for c in cfg.controller_names if c in doc[k]}
                                   for k in doc if "_vs_" in k}
                    (d / "report.md").write_text(run_report(doc["scenario"], runs, comparisons))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:  # a corrupted or foreign file: one line
            flags.print_error(prog, "error", f"{d}: its metrics.json or config.json cannot be read ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''}); rerun the run to write them again")
            return 2
        flags.safe_print(f"wrote {write_index(d)}")
    return 0

"""`python -m cddr_mj.report`: tables of a run, paper or study directory; the command lives in cddr_mj.cli.report."""

from cddr_mj.cli.report import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

"""`python -m cddr_mj.study`: studies (Monte Carlo, grids; rerun a row); the command lives in cddr_mj.cli.study."""

from cddr_mj.cli.study import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

"""`python -m cddr_mj.workspace`: workspace maps; the command lives in cddr_mj.cli.workspace."""

from cddr_mj.cli.workspace import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

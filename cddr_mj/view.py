"""`python -m cddr_mj.view`: the interactive viewer; the command lives in cddr_mj.cli.view."""

from cddr_mj.cli.view import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

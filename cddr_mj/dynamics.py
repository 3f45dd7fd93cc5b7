"""`python -m cddr_mj.dynamics SCENARIO [run options]`: a reference's inverse dynamics; the
command lives in cddr_mj.cli.dynamics, the maths in cddr_mj.model.dynamics."""

from cddr_mj.cli.dynamics import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

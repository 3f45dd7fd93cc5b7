"""`python -m cddr_mj.tune`: gain tuning; the command lives in cddr_mj.studies.tune."""

from cddr_mj.studies.tune import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

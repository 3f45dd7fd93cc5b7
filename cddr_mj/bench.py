"""`python -m cddr_mj.bench`: benchmarks against their baselines; the command lives in cddr_mj.studies.bench."""

from cddr_mj.studies.bench import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

"""`python -m cddr_mj.robots {list,show,convert}`; the command lives in cddr_mj.cli.robots.
(`cddr_mj.robot`, singular, is the robot maths: cddr_mj.model.robot.)"""

from cddr_mj.cli.robots import main
from cddr_mj.core.signals import finish

__all__ = ["main"]

if __name__ == "__main__":
    finish(main())

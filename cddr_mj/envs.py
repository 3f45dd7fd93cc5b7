"""`import cddr_mj.envs` registers the Gymnasium environment `cddr_mj/CableRobot-v0`; it
lives in cddr_mj.studies.envs."""

from cddr_mj.studies.envs import ENV_ID, CableRobotEnv, CableRobotVectorEnv

__all__ = ["ENV_ID", "CableRobotEnv", "CableRobotVectorEnv"]

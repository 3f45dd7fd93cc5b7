"""The robot and the description of a run: kinematics, tension distribution, robot files, RunConfig, the RunRecord, the MJCF built from a robot, workspace feasibility."""

"""Many runs: the paper report, tuning, Monte-Carlo and grid studies, benchmarks, the Gymnasium environment."""

"""The plants and the one closed loop that advances B >= 1 runs sample by sample."""

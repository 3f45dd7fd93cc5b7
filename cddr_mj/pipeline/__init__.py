"""One run end to end: the Python API and the experiment that writes a run directory."""

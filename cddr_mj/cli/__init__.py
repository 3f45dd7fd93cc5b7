"""The commands (`python -m cddr_mj.run`, `report`, `workspace`, `view`); each has `main(argv=None) -> int`."""

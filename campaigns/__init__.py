"""The shipped campaign files (package data): the paper's experiments, run by name with ``bt-blind experiment NAME``."""

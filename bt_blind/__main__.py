"""``python -m bt_blind``: the same as the ``bt-blind`` command."""

from bt_blind.cli import entry

entry()

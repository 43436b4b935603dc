"""The campaigns shipped as files (``campaigns/*.yaml``), by name, and a campaign by name or path.

Apart from :mod:`~bt_blind.experiments.campaigns` (what a campaign is) and
:mod:`~bt_blind.experiments.campaignfile` (how a file becomes one), which it uses both.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterator, Mapping
from pathlib import Path

from bt_blind.errors import UsageError
from bt_blind.experiments.campaignfile import load_campaign_file
from bt_blind.experiments.campaigns import Campaign

__all__ = ["CAMPAIGNS", "get_campaign", "shipped_campaigns"]


def shipped_campaigns() -> dict[str, Path]:
    """The campaign files shipped in the ``campaigns`` package, by campaign name (file stem)."""
    import campaigns as pkg

    root = Path(pkg.__file__).parent
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}


class _Shipped(Mapping[str, "Campaign"]):
    """The shipped campaigns by name, each file read on first use."""

    def __init__(self) -> None:
        self._loaded: dict[str, Campaign] = {}

    def __getitem__(self, name: str) -> Campaign:
        if name not in self._loaded:
            path = shipped_campaigns()[name]
            self._loaded[name] = load_campaign_file(path)
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(shipped_campaigns())

    def __len__(self) -> int:
        return len(shipped_campaigns())


#: The paper's campaigns, read from the shipped files ``campaigns/*.yaml``.
CAMPAIGNS: Mapping[str, Campaign] = _Shipped()


def get_campaign(name: str) -> Campaign:
    """A shipped campaign by name, or a campaign file's (a path ending ``.yaml``).

    An unknown name is a UsageError naming the choices (with a did-you-mean).
    """
    if name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name:
        return load_campaign_file(name)
    try:
        return CAMPAIGNS[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(CAMPAIGNS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise UsageError(
            f"unknown campaign '{name}' (choose from {', '.join(CAMPAIGNS)}){hint}"
        ) from None

"""Messages for a name that is not among the valid ones, with the closest valid names."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(name: str, valid: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the valid names closest to ``name`` (empty if none is close)."""
    close = difflib.get_close_matches(name, list(valid), n=3, cutoff=0.6)
    if not close:
        return ""
    return "; did you mean " + " or ".join(repr(c) for c in close) + "?"


def unknown_name(what: str, name: str, valid: Iterable[str]) -> str:
    """The message for an unknown ``name`` of kind ``what``: the valid names and the closest."""
    choices = list(valid)
    listed = ", ".join(choices) if choices else "(none)"
    return f"unknown {what} {name!r}; valid: {listed}{did_you_mean(name, choices)}"

"""The gain rule of the continuous pilots: ``fixed`` (the setting's K) or ``phase_margin``."""

from __future__ import annotations

__all__ = ["effective_settings"]


def effective_settings(settings, factors):
    """The settings a flight flies: with ``gain_rule = "fixed"`` the settings themselves."""
    return settings

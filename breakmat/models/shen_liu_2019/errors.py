"""Exceptions raised by breakmat: every material failure is a :class:`MaterialError`."""

from __future__ import annotations

from ...contract import MaterialError

__all__ = ["BreakageError", "MaterialError"]


class BreakageError(MaterialError):
    """The Shen-Liu update failed at some points (see :class:`~breakmat.contract.MaterialError`
    for ``indices`` and ``reason``)."""

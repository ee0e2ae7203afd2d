"""The base of the results of :mod:`singletrack.regional`: the result protocol plus ``extra``."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..protocol import Result


@dataclass(frozen=True)
class Outcome(Result):
    """:class:`singletrack.protocol.Result` (``status``, ``message``, ``success``, ``to_dict``) with ``extra``.

    ``extra`` (what a search or a run adds: timings, notes) is keyword-only like ``status`` and
    ``message``, so that a result dataclass deriving from this one keeps its own fields first.
    """

    extra: dict = field(default_factory=dict, kw_only=True)

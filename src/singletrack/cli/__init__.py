"""The ``singletrack`` command line, built on :mod:`click`: one module per group of commands.

:mod:`.app` holds the root group :data:`main`, the shared options and the error guard; each
``cmd_*`` module registers its commands on :data:`main` when imported here.
"""

from __future__ import annotations

from . import (  # noqa: F401 - they register commands
    cmd_atlas,
    cmd_basin,
    cmd_branches,
    cmd_chart,
    cmd_frequency,
    cmd_identify,
    cmd_maneuver,
    cmd_model,
    cmd_observer,
    cmd_phase,
    cmd_rational,
    cmd_reproduce,
    cmd_simulate,
    cmd_spectrum,
    cmd_tire,
)
from .app import common_options, emit_json, fail, load_from_cli, main

__all__ = ["main", "common_options", "load_from_cli", "emit_json", "fail"]

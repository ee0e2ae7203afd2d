"""The rooms of the package, in order: each room imports only rooms below it.

This list is the one statement of the package's layers. ``tests/test_layers.py`` reads every
import of every module (at any indentation, and the implicit import of each parent package)
against it, and ``docs/architecture.md`` shows it as rendered by :func:`render`.

A room is a top-level module or a subpackage of :mod:`singletrack`. The rules:

* an import goes only to the same room or a room *below* it in :data:`ROOMS`;
* imports of the package's own modules sit at the top of the file, except in ``cli/`` (each
  command loads what it needs, so ``singletrack --help`` stays fast), in ``__init__`` files
  (lazy public names) and in :data:`LAZY_IMPORTS`, each with its reason;
* no private name (``_x``, or a ``_x`` module) is imported from another room: a room that
  another needs offers a public engine.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Room", "ROOMS", "LAZY_IMPORTS", "room_of", "render"]


class Room(NamedTuple):
    """One room: its name under :mod:`singletrack`, and its purpose in one line."""

    name: str
    purpose: str


#: the rooms from the bottom (imports nothing of the package) to the top (the public names)
ROOMS: tuple[Room, ...] = (
    Room("layers", "this list of rooms and the rules of their imports"),
    Room("version", "the package version, in one place"),
    Room("protocol", "the result protocol: status, message, to_dict; to_xarray, save, load; one JSON encoder"),
    Room("errors", "exception types built on the built-ins (ConfigError(ValueError), …)"),
    Room("checks", "number, gain, delay, pole and key checks with their messages and ranges"),
    Room("batch", "the batch engine: chunks, checkpoints, resume, the Dask client, one collector, execution options"),
    Room("special", "the φ-functions φ₁(x) = (1 − e⁻ˣ)/x, … with numpy and numba twins side by side"),
    Room("layout", "the compiled kernels' array slots and status codes (loads no scheme)"),
    Room("callbacks", "Python callables reachable from compiled kernels, by integer id"),
    Room("tire", "registries of physical laws: pressure, friction, carcass; .tir files and static loads as data"),
    Room("params", "frozen parameter dataclasses (SI units), validation, presets"),
    Room("model", "the ODE-PDE system per axle and its general state-space form"),
    Room("steady", "steady profile, steady force, exact cornering stiffness, equilibria"),
    Room("tabulated", "the steady force as a cubic-Hermite table for compiled kernels"),
    Room("reduced", "the reduced model (τ_z → 0), its linearization, time scales, critical speed"),
    Room("linearization", "the linearized ODE-PDE at an equilibrium, open or closed loop, with delay"),
    Room("control", "steering laws and the delayed saturated feedback, gain and observer design, the loop"),
    Room("assumptions", "the paper's assumptions checked numerically, with witnesses"),
    Room("schemes", "semi-discretizations of the tire PDE and their compiled run kernels"),
    Room("spectra", "the spectrum of the full model: collocation, the exact characteristic function, margins"),
    Room("calibration", "parameters from users' data: data sheets and .tir files mapped onto σ0, L, φ, μ"),
    Room("config", "TOML ↔ parameters: the schema of every section and key"),
    Room("plotting", "figures drawn from result objects only"),
    Room("results", "the result protocol and SimulationResult; xarray, netCDF, .mat, CSV and JSON writers"),
    Room("simulation", "the run API: prepare, advance, stop on events; simulate is its thin user"),
    Room("charts", "stability and observer charts on the batch engine"),
    Room("regional", "equilibria, branches, certificates, phase portraits and basins"),
    Room("response", "frequency response and the handling-test maneuvers"),
    Room("reproduce", "the paper's reproduction: stages and report"),
    Room("cli", "the command line: one module per command"),
    Room("singletrack", "the public names (heavy ones load on first use)"),
)

#: (importing module, imported module) → why the import sits inside a function
LAZY_IMPORTS: dict[tuple[str, str], str] = {}


def room_of(module: str) -> str:
    """The room of a dotted module name (``singletrack.schemes.upwind`` → ``schemes``)."""
    parts = module.split(".")
    if parts[0] != "singletrack":
        raise ValueError(f"not a module of the package: {module!r}")
    return parts[1] if len(parts) > 1 else "singletrack"


def render() -> str:
    """The room list as a Markdown table, bottom room first (the text ``docs/architecture.md`` shows)."""
    lines = ["| # | room | purpose |", "|---|---|---|"]
    for i, room in enumerate(ROOMS, 1):
        name = "`singletrack` (`__init__.py`)" if room.name == "singletrack" else f"`{room.name}`"
        lines.append(f"| {i} | {name} | {room.purpose} |")
    return "\n".join(lines)

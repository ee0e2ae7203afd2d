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

from pathlib import Path
from typing import NamedTuple

__all__ = ["Room", "ROOMS", "LAZY_IMPORTS", "room_of", "render", "write"]


class Room(NamedTuple):
    """One room: its name under :mod:`singletrack`, its purpose in one line, and the paper's labels it owns."""

    name: str
    purpose: str
    paper: str = ""


#: the rooms from the bottom (imports nothing of the package) to the top (the public names)
ROOMS: tuple[Room, ...] = (
    Room("layers", "this list of rooms and the rules of their imports"),
    Room("version", "the package version, in one place"),
    Room("jitcache", "numba's on-disk cache dropped when a source the kernels can depend on changed, checked at the first kernel load"),
    Room("errors", "exception types built on the built-ins (ConfigError(ValueError), …)"),
    Room("protocol", "the result protocol: status, message, to_dict; to_xarray, save, load; one JSON encoder"),
    Room("checks", "number, gain, delay, pole and key checks with their messages and ranges"),
    Room("batch", "the batch engine: chunks, checkpoints, resume, the Dask client, one collector, execution options"),
    Room("special", "the φ-functions φ₁(x) = (1 − e⁻ˣ)/x, … with numpy and numba twins side by side"),
    Room("layout", "the compiled kernels' array slots and status codes (loads no scheme)"),
    Room("callbacks", "Python callables reachable from compiled kernels, by integer id"),
    Room("tire", "registries of physical laws: pressure, friction, carcass; .tir files and static loads as data",
         "Parametrizations 1 and 2"),
    Room("params", "frozen parameter dataclasses (SI units), validation, presets", "tab:parameters2"),
    Room("model", "the ODE-PDE system per axle and its general state-space form",
         "eq:originalSystems, eq:rigid, eq:slipAngles, Eq:PDEz, Eq:PDEzFlex, eq:Fi, eq:operatorK"),
    Room("steady", "steady profile, steady force, exact cornering stiffness, equilibria",
         "prop:pass, eq:functionPhi, eq:matrixCorn, eq:equilibrium"),
    Room("tabulated", "the steady force as a cubic-Hermite table for compiled kernels", "eq:functionPhi"),
    Room("reduced", "the reduced model (τ_z → 0), its linearization, time scales, critical speed",
         "eq:X_deltaRed0, eq:A1tilde, eq:tau_xOpen"),
    Room("linearization", "the linearized ODE-PDE at an equilibrium, open or closed loop, with delay",
         "eq:originalSystems linearized"),
    Room("control", "steering laws and the delayed saturated feedback, gain and observer design, the loop",
         "eq:controlLwX, sect:Controllllll, eq:tau_xClosed"),
    Room("assumptions", "the paper's assumptions checked numerically, with witnesses",
         "ass:ODEf, ass:ODEf2, ass:differ, ass:stabilizability"),
    Room("schemes", "semi-discretizations of the tire PDE and their compiled run kernels", "Eq:PDEz, Eq:PDEzFlex"),
    Room("spectra", "the spectrum of the full model: collocation, the exact characteristic function, margins",
         "eq:originalSystems linearized, eq:operatorK"),
    Room("calibration", "parameters from users' data: data sheets and .tir files mapped onto σ0, L, φ, μ"),
    Room("config", "TOML ↔ parameters: the schema of every section and key"),
    Room("plotting", "figures drawn from result objects only"),
    Room("results", "the result protocol and SimulationResult; xarray, netCDF, .mat, CSV and JSON writers"),
    Room("simulation", "the run API: prepare, advance, stop on events; simulate is its thin user"),
    Room("charts", "stability and observer charts on the batch engine", "figureForcePostdocrg"),
    Room("regional", "equilibria, branches, certificates, phase portraits and basins",
         "eq:equilibrium, eq:X_deltaRed0"),
    Room("response", "frequency response and the handling-test maneuvers"),
    Room("rational", "certified finite-order (rational) models of the exact loop, and the Padé comparison"),
    Room("identification", "parameters from test logs and frequency responses: weighted least squares, intervals, "
         "identifiability"),
    Room("reproduce", "the paper's reproduction: stages and report", "sect:numerical"),
    Room("cli", "the command line: one module per command"),
    Room("singletrack", "the public names, each loaded on first use"),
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
    lines = ["| # | room | purpose | paper |", "|---|---|---|---|"]
    for i, room in enumerate(ROOMS, 1):
        name = "`singletrack` (`__init__.py`)" if room.name == "singletrack" else f"`{room.name}`"
        paper = ", ".join(f"`{x.strip()}`" for x in room.paper.split(",")) if room.paper else ""
        lines.append(f"| {i} | {name} | {room.purpose} | {paper} |")
    return "\n".join(lines)


BEGIN, END = "<!-- rooms: generated by `python -m singletrack.layers docs/architecture.md` -->", "<!-- rooms: end -->"


def write(path) -> bool:
    """Replace the generated block of a Markdown file (between the two markers) by :func:`render`.

    Returns True when the file changed.
    """
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise ValueError(f"{p}: no generated block (the lines {BEGIN!r} … {END!r})")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{render()}\n{END}{tail}"
    if new != text:
        p.write_text(new, encoding="utf-8")
    return new != text


if __name__ == "__main__":
    import sys

    for arg in sys.argv[1:]:
        print(f"{arg}: {'updated' if write(arg) else 'up to date'}")

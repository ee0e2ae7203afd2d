"""The package layout: every public name survives every import, and no import cycle exists.

Python binds a submodule onto its package when it is imported. A submodule named like a
public function would replace it (``st.spectrum`` would become a module). These tests import
every submodule first and then check every public name, and read the import graph of the
source tree.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import types
from pathlib import Path

import numpy as np
import pytest

import singletrack as st

from .test_layers import _cycles  # Tarjan's strongly connected components, written once

SRC = Path(st.__file__).parent


def _all_modules():
    return sorted(m.name for m in pkgutil.walk_packages(st.__path__, "singletrack.") if not m.name.endswith("__main__"))


def test_public_names_survive_importing_every_submodule():
    for name in _all_modules():
        importlib.import_module(name)
    modules = [n for n in st.__all__ if isinstance(getattr(st, n), types.ModuleType)]
    assert modules == [], f"public names shadowed by submodules: {modules}"
    # the four capabilities the layout once broke, called after every import
    params = st.paper()
    assert isinstance(params, st.Params)
    model = st.SingleTrack(params)
    lin = st.linearize(model)
    assert lin.A1.shape == (2, 2)
    sp = st.spectrum(model, count=2)
    assert sp.status >= 0 and np.isfinite(sp.eigenvalues[0])
    res = st.simulate(model, t_end=0.01)
    assert res.success


def test_no_submodule_is_named_like_a_public_name_of_its_package():
    clashes = []
    for name in ["singletrack", *_all_modules()]:
        mod = importlib.import_module(name)
        if not hasattr(mod, "__path__"):
            continue
        subs = {m.name for m in pkgutil.iter_modules(mod.__path__)}
        public = set(getattr(mod, "__all__", ()))
        clashes += [f"{name}.{s}" for s in subs & public]
    assert clashes == []


def _import_graph(include_local: bool):
    mods = {}
    for p in SRC.rglob("*.py"):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        init = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if init else parts)] = (p, init)
    graph = {m: set() for m in mods}
    for m, (p, init) in mods.items():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if not include_local and id(node) not in top:
                continue
            targets = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = (m.split(".") if init else m.split(".")[:-1])[: None if node.level == 1 else 1 - node.level]
                    t = ".".join(base + ([node.module] if node.module else []))
                else:
                    t = node.module or ""
                targets = [f"{t}.{a.name}" if f"{t}.{a.name}" in mods else t for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                # a module importing its own ancestor package (for __version__) is not a cycle edge
                if t in mods and t != m and not m.startswith(t + "."):
                    graph[m].add(t)
    return graph


@pytest.mark.parametrize("include_local", [False, True], ids=["module-level", "with-local-imports"])
def test_no_import_cycle(include_local):
    assert _cycles(_import_graph(include_local)) == []


def test_cycle_detector_can_fail():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c"]]


#: ``singletrack.__all__`` at 1bf5f6e, before the layers were made true: each name must keep working
API_BEFORE_LAYERS = (
    'AxleModel', 'BasinResult', 'CallableLaw', 'ChartResult', 'Config', 'ConfigError', 'Constant', 'Custom', 'Design',
    'DesignError', 'Equilibrium', 'EquilibriumSet', 'Exponential', 'FRICTION_LAWS', 'FrequencyResponse', 'GeneralForm',
    'ObserverDesign', 'PRESETS', 'PRESSURES', 'Parabolic', 'ParameterError', 'Params', 'ReducedModel', 'SCHEMES',
    'SchemeError', 'SimulationResult', 'SingleTrack', 'SingletrackError', 'SpectrumResult', 'SteadyState', 'Stribeck',
    'TireParams', 'Uniform', 'VehicleParams', '__version__', 'basin', 'build_model', 'check_assumptions',
    'commented_config', 'cornering_stiffness', 'delay_margin', 'design', 'design_observer', 'equilibria', 'equilibrium',
    'equilibrium_branches', 'frequency_response', 'from_physical', 'import_tir', 'linearize', 'load_config', 'paper',
    'phase_portrait', 'read_tir', 'reduce', 'simulate', 'spectrum', 'stability_chart', 'static_loads', 'steady_force',
    'steady_state',
)


@pytest.mark.parametrize("name", API_BEFORE_LAYERS)
def test_every_earlier_public_name_still_works(name):
    assert name in st.__all__
    value = getattr(st, name)
    assert not isinstance(value, types.ModuleType)
    assert value is not None


def test_every_public_name_resolves():
    missing = [n for n in st.__all__ if not hasattr(st, n)]
    assert missing == []

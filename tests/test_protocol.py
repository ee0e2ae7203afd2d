"""The result protocol (:mod:`singletrack.protocol`) held by every result class of the package.

Every subclass of :class:`~singletrack.protocol.Result` reachable from the public modules is
found by importing them all; each has a factory below that makes a (small, real where cheap)
instance. Every instance has ``status``, ``message``, ``success`` and a strict-JSON
``to_dict``; every gridded one survives ``save`` → ``load`` with equal values, and its file
carries the protocol's attribute names; no class declares ``success`` itself.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import pkgutil
import warnings
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import singletrack as st
from singletrack import protocol
from singletrack.control.observer import design_observer
from singletrack.errors import ConfigError
from singletrack.protocol import (
    ATTR_CONFIG,
    ATTR_KIND,
    ATTR_MESSAGE,
    ATTR_STATUS,
    ATTR_VERSION,
    LEGACY_ATTRS,
    GriddedResult,
    Result,
)
from singletrack.regional import certify, equilibria, equilibrium_branches, load_branches, phase_portrait
from singletrack.response.maneuvers import ManeuverResult
from singletrack.results import SimulationResult
from singletrack.steady import SteadyState

TIR = Path(__file__).parent / "data" / "pac2002_test.tir"
GAIN = [[-0.3, -0.2], [0.0, 0.0]]


# ------------------------------------------------------------------------------------------
# discovery
# ------------------------------------------------------------------------------------------


def _public_modules():
    names = ["singletrack"]
    for info in pkgutil.walk_packages(st.__path__, "singletrack."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return names


def _bases():
    from singletrack.batch import BatchResult

    return (BatchResult,)


#: abstract bases of results in public modules (the batch jobs' provenance): no instance of their own
BASES = _bases()


def result_classes() -> dict[str, type]:
    """Every subclass of Result defined in a public module of the package (bases in private ones,
    such as ``regional._outcome.Outcome``, are not results)."""
    for name in _public_modules():
        importlib.import_module(name)
    out, todo = {}, [Result]
    while todo:
        for sub in todo.pop().__subclasses__():
            todo.append(sub)
            public = not any(part.startswith("_") for part in sub.__module__.split(".")[1:])
            if sub.__module__.startswith("singletrack.") and public and sub not in (GriddedResult, *BASES):
                out[f"{sub.__module__}.{sub.__qualname__}"] = sub
    return out


def own_success(cls) -> list[str]:
    """The classes in ``cls``'s MRO, the protocol's Result apart, that define ``success`` themselves."""
    return [k.__qualname__ for k in cls.__mro__ if k is not Result and "success" in vars(k)]


# ------------------------------------------------------------------------------------------
# one instance per class
# ------------------------------------------------------------------------------------------


@functools.cache
def _model():
    return st.SingleTrack(st.paper())


@functools.cache
def _equilibrium():
    return st.equilibrium(_model(), lateral_acceleration=2.0)


@functools.cache
def _simulation():
    return st.simulate(None, t_end=0.02)


@functools.cache
def _frequency():
    from singletrack.response.frequency import frequency_response

    return frequency_response(_model(), omega=np.geomspace(0.1, 10.0, 5), gain=GAIN)


@functools.cache
def _tir():
    from singletrack.calibration.fitting import import_tir

    return import_tir(TIR, 4000.0)


def _maneuver_nested():
    """A maneuver holding runs, an exact response, a profile and non-finite metrics (synthetic)."""
    from singletrack.control.laws import RampStep

    sim = _simulation()
    return ManeuverResult("step", {"full": {"gain": 1.5, "none": None, "inf": math.inf, "nan": math.nan},
                                   "series": np.arange(3.0), "flags": [True, False], "pair": (1, "a")},
                          ["settling time"], [sim], [sim],
                          {"exact": _frequency(), "profile": RampStep(0.01, 0.0, 0.2, 0.1), "H1": np.array([1 + 2j])},
                          {"gain": "-"}, -1, "a run stopped", 0.5)


def _reproduction():
    from singletrack.reproduce.stages import Reproduction, StageOutput

    stage = StageOutput("force", figures=[("typical_force", "caption")], info={"wall_s": 0.1, "nan": math.nan})
    return Reproduction(Path("out"), (stage,), status=0, message="all stages succeeded")


def _chart():
    return st.stability_chart(None, "vx:10:60:2", "understeer_index:0.5:1.5:2",
                              execution=st.ExecutionOptions(scheduler="serial", progress=False))


def _basin():
    return st.basin(None, "beta:-0.05:0.05:2", "r:-0.16:0.16:2", models="reduced", t_end=1.0,
                    execution=st.ExecutionOptions(scheduler="serial", progress=False))


def _observer_chart():
    from singletrack.charts.observer import observer_chart

    return observer_chart(st.paper(), [20.0, 40.0], [2.0], kind="poles", outputs=("r",),
                          execution=st.ExecutionOptions(scheduler="serial", progress=False))


def _pade():
    from singletrack.rational.pade import pade_comparison

    return pade_comparison(_model(), gain=GAIN, delay=0.02, omega_max=20.0, tol=1e-3, n_check=100, sweep=(1,))


@functools.lru_cache(maxsize=1)
def _identification():
    """A one-parameter fit (I_z) to a short noisy log of the paper's car at 10 m/s, open loop.

    The log starts at rest with δ(0) = 0, as a log must (a step at t = 0 from rest would be
    read as starting at the equilibrium of δ(0))."""
    from singletrack.control.laws import RampStep
    from singletrack.identification import Log

    cfg = st.load_config(preset="paper", overrides=["vehicle.vx=10.0"])
    r = st.simulate(st.SingleTrack(cfg.params), t_end=1.0, inputs=RampStep(0.01, 0.0, 0.1, 0.2), x0=(0.0, 0.0),
                    z0=[0.0, 0.0], output_dt=0.01, controller=None, gain=None)
    noise = 1e-3 * np.random.default_rng(0).standard_normal(r.t.size)
    log = Log(source="step", t=r.t, delta=r.U, channels={"r": r.X[:, 1] + noise})
    return st.identify(cfg, [log], ["vehicle.Iz"], profile=False)


#: class name -> a factory of one instance (a class without one fails test_every_result_class_has_a_factory)
FACTORIES = {
    "SimulationResult": _simulation,
    "SpectrumResult": lambda: st.spectrum(_model(), gain=GAIN, delay=0.02, count=3),
    "DelayMargin": lambda: st.delay_margin(_model(), gain=GAIN),
    "Reproduction": _reproduction,
    "FrequencyResponse": _frequency,
    "ManeuverResult": _maneuver_nested,
    "ObserverDesign": lambda: design_observer(_model(), st.reduce(_model()), ("r",), poles=(-20.0, -25.0)),
    "Design": lambda: st.design(st.reduce(_model()), (-5.0, -7.5)),
    "SteadyState": lambda: st.steady_state(_model(), np.linspace(0.0, 0.1, 4)),
    "Equilibrium": _equilibrium,
    "EquilibriumSet": lambda: equilibria(_model(), (0.01, 0.0), spectra=False),
    "EquilibriumBranches": lambda: equilibrium_branches(_model(), "delta1", n=11),
    "PhasePortrait": lambda: phase_portrait(_model().params, n=2, t_end=0.2, full=False, starts=[(0.0, 0.0)]),
    "Certificate": lambda: certify(_model(), _equilibrium()),
    "TirImport": _tir,
    "FrictionFit": lambda: _tir().fit,
    "TrajectoryBatch": lambda: st.reduced_batch(_model(), np.array([[0.0, 0.0], [0.3, -0.2]]), t_end=2.0,
                                                attractors=[{"x_star": (0.0, 0.0), "P": np.eye(2), "c": 1e-4}]),
    "RationalModel": lambda: st.rational_model(_model(), omega_max=20.0, tol=1e-3),
    "PadeComparison": lambda: _pade(),
    "TireAtlas": lambda: st.tire_atlas(_model().params, [5.0, 20.0], outputs=("r", "ay"), n_omega=30),
    # written by other rooms; used once their classes join the protocol
    "ChartResult": _chart,
    "BasinResult": _basin,
    "ObserverChartResult": _observer_chart,
    "IdentificationResult": _identification,
}

CLASSES = result_classes()
#: the classes this issue put on the protocol: each must stay a Result
EXPECTED = {"SimulationResult", "SpectrumResult", "DelayMargin", "Reproduction", "FrequencyResponse", "ManeuverResult",
            "ObserverDesign", "Design", "SteadyState", "Equilibrium", "EquilibriumSet", "EquilibriumBranches",
            "PhasePortrait", "Certificate", "TirImport", "FrictionFit"}
GRIDDED = {"SimulationResult", "SpectrumResult", "FrequencyResponse", "ManeuverResult", "Design", "SteadyState",
           "Equilibrium", "EquilibriumBranches"}


@functools.cache
def instance(name: str):
    return FACTORIES[name]()


def _ids(d):
    return sorted(d)


# ------------------------------------------------------------------------------------------
# every class
# ------------------------------------------------------------------------------------------


def test_every_result_class_has_a_factory_and_none_is_missing():
    names = {cls.__name__ for cls in CLASSES.values()}
    assert EXPECTED <= names, f"no longer a protocol.Result: {sorted(EXPECTED - names)}"
    gridded = {c.__name__ for c in CLASSES.values() if issubclass(c, GriddedResult)}
    assert GRIDDED <= gridded, f"no longer a protocol.GriddedResult: {sorted(GRIDDED - gridded)}"
    missing = sorted(names - set(FACTORIES))
    assert not missing, f"add a factory to FACTORIES for {missing}"
    assert len(names) == len(CLASSES), "two result classes share a name"


@pytest.mark.parametrize("key", _ids(CLASSES))
def test_no_class_declares_its_own_success(key):
    assert own_success(CLASSES[key]) == [], "success is protocol.Result's: derive it from status"


def test_the_success_check_can_fail():
    @dataclass(frozen=True)
    class Own(Result):
        @property
        def success(self):  # the mistake the test above catches
            return True

    @dataclass(frozen=True)
    class Fine(Result):
        x: int = 0

    assert own_success(Own) == [Own.__qualname__] and own_success(Fine) == []


@pytest.mark.parametrize("key", _ids(CLASSES))
def test_status_message_success_and_a_strict_json_dict(key):
    obj = instance(CLASSES[key].__name__)
    assert isinstance(obj, CLASSES[key])
    assert isinstance(obj.status, int) and not isinstance(obj.status, bool)
    assert isinstance(obj.message, str) and obj.message
    assert obj.success is (obj.status >= 0)
    d = obj.to_dict()
    assert d["status"] == obj.status and d["message"] == obj.message and d["success"] is obj.success
    text = json.dumps(d, allow_nan=False)     # strict JSON: no NaN, no Infinity, no numpy
    assert json.loads(text) == d
    assert json.loads(obj.to_json()) == d


GRIDDED_KEYS = [k for k in _ids(CLASSES) if issubclass(CLASSES[k], GriddedResult)]


@pytest.mark.parametrize("key", GRIDDED_KEYS)
def test_gridded_results_round_trip_through_one_netcdf_file(key, tmp_path):
    cls = CLASSES[key]
    obj = instance(cls.__name__)
    path = obj.save(tmp_path / "result")
    assert path == tmp_path / "result.nc" and path.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.nc"]          # one file, nothing else
    back = cls.load(path)
    assert type(back) is cls
    assert back.to_xarray().identical(obj.to_xarray())
    assert back.to_dict() == obj.to_dict()
    assert (back.status, back.message) == (obj.status, obj.message)
    for f in fields(obj):
        a, b = getattr(obj, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), f.name
    assert cls.load(tmp_path / "result").to_dict() == obj.to_dict()         # the same suffix rule


@pytest.mark.parametrize("key", GRIDDED_KEYS)
def test_every_file_has_the_same_attribute_names(key, tmp_path):
    obj = instance(CLASSES[key].__name__)
    with xr.open_dataset(obj.save(tmp_path / "r.nc")) as ds:
        attrs = dict(ds.attrs)
    assert attrs[ATTR_KIND] == type(obj).__name__ and attrs[ATTR_VERSION] == (
        getattr(obj, "version", None) or st.__version__)
    assert int(attrs[ATTR_STATUS]) == obj.status and attrs[ATTR_MESSAGE] == obj.message
    legacy = {old for olds in LEGACY_ATTRS.values() for old in olds}
    assert not legacy & set(attrs), f"a legacy spelling in {key}: {sorted(legacy & set(attrs))}"


def test_files_for_people_carry_the_same_names(tmp_path):
    sim, fr = _simulation(), _frequency()
    files = [p for p in sim.export(tmp_path / "run", plot=False) if p.suffix == ".nc"]
    files.append(fr.to_netcdf(tmp_path / "frequency.nc"))
    for p in files:
        with xr.open_dataset(p) as ds:
            assert ds.attrs[ATTR_VERSION] == st.__version__ and ATTR_KIND in ds.attrs, p
            assert "version" not in ds.attrs and "config" not in ds.attrs, p
    with xr.open_dataset(files[0]) as ds:
        assert "[vehicle]" in ds.attrs[ATTR_CONFIG]


def test_a_file_of_another_type_is_refused(tmp_path):
    p = instance("Design").save(tmp_path / "design.nc")
    with pytest.raises(ConfigError, match="SteadyState.save"):
        SteadyState.load(p)
    with pytest.raises(ConfigError, match="existing"):
        SteadyState.load(tmp_path / "missing.nc")


# ------------------------------------------------------------------------------------------
# old files, the deprecated folder save, the tree
# ------------------------------------------------------------------------------------------


def _as_legacy(path, title):
    """The file of ``path`` as an earlier version wrote it: ``version``, ``config``, no kind."""
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    for new, (old,) in LEGACY_ATTRS.items():
        if new in ds.attrs:
            ds.attrs[old] = ds.attrs.pop(new)
    for k in (ATTR_KIND, "has_estimate", "stats", "vx", "extra"):
        ds.attrs.pop(k, None)
    assert ds.attrs["title"] == title
    ds.to_netcdf(path.with_name("legacy.nc"))
    return path.with_name("legacy.nc")


def test_readers_accept_the_spellings_of_earlier_versions(tmp_path):
    sim = _simulation()
    old = SimulationResult.load(_as_legacy(sim.save(tmp_path / "s.nc"), "singletrack ODE-PDE simulation"))
    assert old.version == sim.version and old.config == SimulationResult.load(sim.save(tmp_path / "t.nc")).config
    np.testing.assert_array_equal(old.X, sim.X)
    B = instance("EquilibriumBranches")
    (tmp_path / "b").mkdir()
    old = load_branches(_as_legacy(B.save(tmp_path / "b" / "branches.nc"), "singletrack equilibrium branches"))
    assert old.config_toml == B.config_toml and len(old.branches) == len(B.branches)


def test_simulation_save_of_a_folder_is_deprecated_and_exports(tmp_path):
    sim = _simulation()
    (tmp_path / "run").mkdir()
    with pytest.warns(DeprecationWarning, match="export"):
        files = sim.save(tmp_path / "run")
    names = {Path(f).name for f in files}
    assert {"result.mat", "result.nc", "simulation.png", "timeseries.csv"} <= names
    with pytest.warns(DeprecationWarning):
        sim.save(tmp_path / "other", plot=False)
    assert (tmp_path / "other" / "result.nc").is_file()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sim.save(tmp_path / "one").name == "one.nc"
    np.testing.assert_array_equal(SimulationResult.load(tmp_path / "run").z, sim.z)   # a folder: its result.nc


def test_nested_results_and_data_survive_the_file(tmp_path):
    res = instance("ManeuverResult")
    back = type(res).load(res.save(tmp_path / "m.nc"))
    assert back.data["profile"] == res.data["profile"]
    assert back.data["H1"].dtype.kind == "c" and back.data["H1"][0] == 1 + 2j
    assert math.isinf(back.metrics["full"]["inf"]) and math.isnan(back.metrics["full"]["nan"])
    assert back.metrics["full"]["none"] is None and back.metrics["pair"] == (1, "a")
    np.testing.assert_array_equal(back.runs[0].z_delta, res.runs[0].z_delta)
    ex = back.data["exact"]
    assert ex.linearization is None and np.array_equal(ex.full["r"], res.data["exact"].full["r"])
    np.testing.assert_array_equal(ex.equilibrium.C, res.data["exact"].equilibrium.C)
    with pytest.raises(TypeError, match="data.bad"):
        protocol.tree_to_dataset({"data": {"bad": object()}})


def test_to_jsonable_is_the_one_encoder():
    v = {"a": np.float32(1.5), "b": np.array([1, np.inf]), "c": 1 + 2j, "d": (np.int64(3), np.bool_(True)),
         "e": Path("x"), 2: np.nan}
    assert protocol.to_jsonable(v) == {"a": 1.5, "b": [1.0, None], "c": [1.0, 2.0], "d": [3, True], "e": "x",
                                       "2": None}
    assert protocol.to_jsonable([np.inf, -np.inf, np.nan], nonfinite="string") == ["inf", "-inf", "nan"]
    assert protocol.to_jsonable(object, default=lambda o: o.__name__) == "object"
    assert protocol.read_json_attr(protocol.json_attr({"x": [np.inf]})) == {"x": [math.inf]}
    with pytest.raises(ConfigError, match="nonfinite"):
        protocol.to_jsonable(1.0, nonfinite="drop")


def test_writing_a_file_does_not_load_distributed(tmp_path):
    """xarray's writer imports ``distributed`` to choose its write lock (0.3 s of every command that
    writes a file); with no ``distributed`` loaded the package's writer keeps it out, the file reads
    back, and a later ``import distributed`` still works. In a fresh process, where no test loaded it."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, xarray as xr\n"
        "from singletrack.protocol import save_dataset, open_dataset\n"
        f"p = save_dataset(xr.Dataset({{'a': ('x', np.arange(3.0) + 1j)}}), {str(tmp_path / 'f.nc')!r})\n"
        "loaded = sorted(k for k in sys.modules if 'distributed' in k.split('.'))\n"
        "back = open_dataset(p)['a'].values.tolist()\n"
        "import distributed\n"
        "print(loaded, back, distributed.__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] [1j, (1+1j), (2+1j)] distributed"

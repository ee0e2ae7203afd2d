"""``singletrack branches``: the command against the API it calls, its files, its summary and its errors."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from singletrack.cli import main
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.regional import equilibrium_branches, load_branches
from singletrack.regional.continuation import check_alpha_max

FIELDS = ("delta1", "beta", "r", "ay", "vx")


def run(*args):
    return CliRunner().invoke(main, ["branches", *args])


def assert_same_branches(ds, B):
    """The dataset holds exactly the API's branches (concatenated along `point`) and changes of type."""
    assert ds.attrs["parameter"] == B.parameter and ds.attrs["branches"] == len(B.branches)
    for k in FIELDS:
        np.testing.assert_array_equal(ds[k].values, np.concatenate([getattr(b, k) for b in B.branches]))
    np.testing.assert_array_equal(ds["alpha"].values, np.concatenate([b.alpha for b in B.branches]))
    np.testing.assert_array_equal(ds["branch"].values,
                                  np.concatenate([np.full(len(b.delta1), i) for i, b in enumerate(B.branches)]))
    assert ds["type"].values.tolist() == [t for b in B.branches for t in b.types]
    np.testing.assert_array_equal(ds["stable"].values, np.concatenate([b.stable for b in B.branches]))
    assert ds.sizes["fold"] == len(B.folds)
    for j, f in enumerate(B.folds):
        for k in FIELDS:
            assert ds[f"fold_{k}"].values[j] == f[k]
        assert (ds["fold_from"].values[j], ds["fold_to"].values[j]) == (f["from"], f["to"])
        assert ds["fold_branch"].values[j] == f["branch"] and ds["fold_index"].values[j] == f["index"]
    assert ds["delta1"].attrs["units"] == "rad" and ds["r"].attrs["units"] == "rad/s"
    assert ds["ay"].attrs["units"] == "m/s^2" and "long_name" in ds["beta"].attrs


@pytest.fixture(scope="module")
def api_steering():
    return equilibrium_branches(SingleTrack(paper()), "delta1", alpha_max=0.3)


def test_steering_command_writes_the_api_branches(tmp_path, api_steering):
    out = tmp_path / "d"
    r = run("--preset", "paper", "--alpha-max", "0.3", "--out", str(out), "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    B = api_steering
    with xr.open_dataset(out / "branches.nc") as ds:
        assert_same_branches(ds, B)
        assert json.loads(ds.attrs["settings"])["alpha_max"] == 0.3
    # the changes of type the API reports, in the JSON; at 50 m/s two folds where the stable node meets a saddle
    assert len(B.folds) == 2 and all(f["stability_changes"] for f in B.folds)
    assert [{k: f[k] for k in B.folds[0]} for f in d["folds"]] == B.folds
    assert d["stability_changes"] == d["folds"]
    for f in d["folds"]:
        b = B.branches[f["branch"]]
        assert f["next"]["delta1"] == b.delta1[f["index"] + 1] and b.types[f["index"] + 1] == f["to"]
    assert [b["types"] for b in d["branches"]] == [["saddle", "stable node", "saddle"]]
    assert d["branches"][0]["delta1"] == [float(B.branches[0].delta1.min()), float(B.branches[0].delta1.max())]
    for name in ("handling.png", "bifurcation.png"):
        assert (out / name).stat().st_size > 5_000 and d["files"][name] == str(out / name)
    # the loader gives back the same result
    L = load_branches(out / "branches.nc")
    assert L.parameter == "delta1" and L.folds == B.folds and L.status == B.status and L.message == B.message
    for a, b in zip(L.branches, B.branches, strict=True):
        for k in (*FIELDS, "alpha"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
        assert list(a.types) == list(b.types)


def test_steering_text_names_each_fold(tmp_path, api_steering):
    r = run("--alpha-max", "0.3", "--out", str(tmp_path / "t"), "--no-plot")
    assert r.exit_code == 0, r.output
    for f in api_steering.folds:
        assert f"at δ₁ = {f['delta1']:.6g} rad: a_y = {f['ay']:.6g} m/s², β* = {f['beta']:.6g} rad" in r.stdout
    assert r.stdout.count("(stability changes)") == 2 and "saddle → stable node → saddle" in r.stdout
    assert not (tmp_path / "t" / "handling.png").exists() and (tmp_path / "t" / "branches.nc").exists()


def legend_and_insets(fig):
    import matplotlib.pyplot as plt

    ax = fig.axes[0]
    out = [t.get_text() for t in fig.legends[0].get_texts()], len(ax.child_axes)
    plt.close(fig)
    return out


def test_figures_legend_and_an_inset_only_where_the_stable_part_is_too_small(api_steering):
    from singletrack.plotting.branches import plot_bifurcation, plot_handling

    m20 = SingleTrack(paper().with_vx(20.0))
    legend = ["stable (reduced model)", "unstable", "change of stability"]
    # 50 m/s: the stable node lives within |δ1| < 0.016°, too small to see without the inset
    assert legend_and_insets(plot_bifurcation(api_steering)) == (legend, 1)
    assert legend_and_insets(plot_handling(api_steering)) == (legend, 1)
    assert legend_and_insets(plot_handling(equilibrium_branches(m20, "delta1", alpha_max=0.3))) == (legend, 0)
    V = equilibrium_branches(SingleTrack(paper()), "vx", values=[40.0, 50.0, 60.0])
    assert legend_and_insets(plot_bifurcation(V)) == (legend, 0)   # stable along a line: nothing to enlarge


def test_speed_command_writes_the_api_branches(tmp_path):
    from singletrack.reduced import critical_speed_of

    out = tmp_path / "v"
    r = run("--parameter", "vx", "--values", "54:62:5", "--out", str(out))
    assert r.exit_code == 0, r.output
    V = equilibrium_branches(SingleTrack(paper()), "vx", values=np.linspace(54.0, 62.0, 5))
    with xr.open_dataset(out / "branches.nc") as ds:
        assert_same_branches(ds, V)
        assert json.loads(ds.attrs["settings"])["values"] == [54.0, 56.0, 58.0, 60.0, 62.0]
    # the pitchfork at the critical speed: the stable node becomes a saddle between two grid speeds
    (f,) = [f for f in V.folds if f["from"] == "stable node"]
    vcr = critical_speed_of(paper())
    assert f["vx"] <= vcr <= f["vx"] + 2.0
    assert f"between v_x = {f['vx']:.6g} and {f['vx'] + 2.0:.6g} m/s" in r.stdout
    assert "stable node → saddle (stability changes)" in r.stdout
    assert (out / "bifurcation.png").stat().st_size > 5_000
    assert not (out / "handling.png").exists()   # no handling diagram at a constant steering


@pytest.mark.parametrize("args, key", [
    (["--parameter", "yaw_rate"], "--parameter"),
    (["--parameter", "vx"], "--values"),
    (["--parameter", "vx", "--values", "20:60:1"], "--values"),
    (["--parameter", "vx", "--values", "0:60:5"], "--values"),
    (["--parameter", "vx", "--values", "-10:60:5"], "--values"),
    (["--parameter", "vx", "--values", "60:20:5"], "--values"),
    (["--parameter", "vx", "--values", "20:60"], "--values"),
    (["--parameter", "vx", "--values", "20:sixty:5"], "--values"),
    (["--alpha-max", "0"], "--alpha-max"),
    (["--alpha-max", "-0.1"], "--alpha-max"),
    (["--alpha-max", "1.6"], "--alpha-max"),
    (["--alpha-max", "nan"], "--alpha-max"),
    (["--values", "20:60:5"], "--values"),
    (["--delta1", "0.01"], "--delta1"),
    (["--parameter", "vx", "--values", "20:60:5", "--alpha-max", "0.3"], "--alpha-max"),
    (["--parameter", "vx", "--values", "20:60:5", "--delta1", "2"], "--delta1"),
])
def test_bad_input_exits_2_naming_the_key(tmp_path, args, key):
    out = tmp_path / "bad"
    r = run(*args, "--out", str(out))
    assert r.exit_code == 2, r.output
    assert r.output.startswith("singletrack: error: ") and f"`{key}`" in r.output
    assert "Traceback" not in r.output and not out.exists()


def test_alpha_max_range_and_the_loader_refuses_other_files(tmp_path):
    assert check_alpha_max(math.pi / 2) == math.pi / 2    # (0, π/2]: the upper bound is allowed
    with pytest.raises(ConfigError, match="alpha_max"):
        check_alpha_max(math.pi / 2 + 1e-9)
    with pytest.raises(ConfigError, match="alpha_max"):
        equilibrium_branches(SingleTrack(paper()), "delta1", alpha_max=0.0)
    xr.Dataset(attrs={"title": "something else"}).to_netcdf(tmp_path / "other.nc")
    with pytest.raises(ConfigError, match="branches.nc"):
        load_branches(tmp_path / "other.nc")
    with pytest.raises(ConfigError, match="existing"):
        load_branches(tmp_path / "missing.nc")

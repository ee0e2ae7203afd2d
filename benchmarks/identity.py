"""Bit-identity of the refactored package against an older commit: simulations, chart cells, basin verdicts.

``python -m benchmarks.identity save FILE.npz`` runs the cases below with the ``singletrack`` on
``sys.path`` and stores every output array; ``python -m benchmarks.identity compare A.npz B.npz``
says, array by array, whether two such files are bit-identical (``np.array_equal``, NaN equal to
NaN). Only the public API is used, so the same script runs on either side of a refactoring:

    PYTHONPATH=/path/to/old/src python -m benchmarks.identity save old.npz
    python -m benchmarks.identity save new.npz
    python -m benchmarks.identity compare old.npz new.npz

The cases: 20 simulations (the four registered schemes × the paper's closed loop, a sine with
dwell under gain, delay and saturation, a ramp step with a held delay history, and runs stopped
by the β bound and by the z bound), a 6 × 5 stability chart (its cells' max Re λ and verdicts),
and a 12 × 12 basin of both models (verdicts and decision times).
"""

from __future__ import annotations

import sys

import numpy as np

SCHEMES = ("characteristics", "upwind", "dde", "quasi-static")
SIM_FIELDS = ("t", "X", "U", "Fy", "alpha", "norm", "z1", "t_z", "z", "z_delta")


def _cases():
    import singletrack as st

    model = st.SingleTrack(st.paper())
    gain = np.array([[-0.3, -0.2], [0.0, 0.0]])
    return model, {
        "paper": dict(t_end=2.0),
        "sine_dwell": dict(t_end=2.5, inputs={"kind": "sine-with-dwell", "delta1": 0.02, "frequency": 0.7,
                                              "dwell": 0.5}, gain=gain, delay=0.02, saturation=0.03),
        "ramp_hold": dict(t_end=1.5, inputs={"kind": "ramp-step", "delta1": 0.01, "rise_time": 0.2},
                          gain=gain, delay=0.05, delay_initial="hold"),
        "beta_bound": dict(t_end=3.0, x0=(0.2, -0.4), gain=np.zeros((2, 2)), bounds=(0.35, 10.0, 1.0)),
        "z_bound": dict(t_end=3.0, x0=(0.2, 0.3), gain=np.zeros((2, 2)), bounds=(10.0, 10.0, 1e-4)),
    }


def collect() -> dict[str, np.ndarray]:
    import warnings

    import singletrack as st

    # the execution keywords are deprecated in the layered release (execution=ExecutionOptions(...)), and
    # the only spelling an older tree knows: the same call runs on either side
    warnings.simplefilter("ignore", DeprecationWarning)

    out: dict[str, np.ndarray] = {}
    model, cases = _cases()
    for case, kw in cases.items():
        for scheme in SCHEMES:
            r = st.simulate(model, scheme=scheme, **kw)
            key = f"sim/{case}/{scheme}"
            out[f"{key}/status"] = np.array(r.status)
            out[f"{key}/message"] = np.array(r.message)
            for f in SIM_FIELDS:
                out[f"{key}/{f}"] = np.asarray(getattr(r, f))
    chart = st.stability_chart(None, "vx:1:60:6", "understeer_index:0.5:1.5:5", progress=False, scheduler="serial")
    ds = chart.to_xarray()
    for name in sorted(ds.data_vars):
        out[f"chart/{name}"] = np.asarray(ds[name].values)
    b = st.basin(None, "beta:-0.3:0.3:12", "r:-0.6:0.6:12", t_end=10.0, scheduler="serial")
    bd = b.to_xarray()
    for name in sorted(bd.data_vars):
        if np.asarray(bd[name].values).dtype.kind in "fiub":
            out[f"basin/{name}"] = np.asarray(bd[name].values)
    return out


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    keys = sorted(set(a.files) | set(b.files))
    bad = 0
    for k in keys:
        if k not in a.files or k not in b.files:
            print(f"MISSING {k} ({'new' if k not in a.files else 'old'} side lacks it)")
            bad += 1
            continue
        x, y = a[k], b[k]
        same = x.shape == y.shape and (np.array_equal(x, y, equal_nan=x.dtype.kind == "f") if x.dtype.kind in "fc"
                                       else np.array_equal(x, y))
        if not same:
            bad += 1
            print(f"DIFFER  {k}: shapes {x.shape} / {y.shape}")
    print(f"{len(keys) - bad} of {len(keys)} arrays bit-identical")
    return 1 if bad else 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 2 and argv[0] == "save":
        data = collect()
        np.savez(argv[1], **data)
        print(f"saved {len(data)} arrays to {argv[1]}")
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        return compare(argv[1], argv[2])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main())

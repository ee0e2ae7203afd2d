"""Named slots of the packed kernel arrays (layout) and the driver-scheme contract.

* every group of slot names is consistent (distinct, inside its array, records in CSV order);
* the packers write what the names say (physics vector, control vector);
* no kernel, packer or reader indexes a packed array with a bare slot number;
* the scheme receives a complete, frozen Problem with read-only arrays.
"""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

import singletrack
from singletrack import layout as L
from singletrack.control.laws import StateFeedback, control_spec
from singletrack.errors import SchemeError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.results import CSV_COLUMNS, STATUS_MESSAGES
from singletrack.schemes._physics import pack_physics, release_callables
from singletrack.schemes.base import Grid, KernelInputs, Problem, Scheme
from singletrack.simulation import simulate
from singletrack.tire.friction import Stribeck
from singletrack.tire.pressure import Exponential


def _group(prefix, exclude=()):
    return {k: v for k, v in vars(L).items() if k.startswith(prefix) and isinstance(v, int) and k not in exclude}


@pytest.mark.parametrize("prefix, size, exclude", [
    ("AX_", L.AX, ()),
    ("INP_", L.NINP, ()),
    ("CT_", L.NCTRL, ()),
    ("BOUND_", L.NBOUND, ()),
    ("HIST_", L.NHIST, ()),
    ("OUT_", L.NOUT, ()),
    ("ZOUT_", L.NZOUT, ()),
    ("ST_", L.NSTATUS, ()),
    ("FAULT_", L.NFAULT, ()),
    ("FUN_", L.NFUN, ()),
    ("TERM_", L.NTERM, ()),
    ("RING_", L.NRING, ()),
    ("W_", L.NW, ()),
    ("DOT_", L.NDOT, ()),
    ("LAW_", L.NLAW, ("LAW_CONSTANT", "LAW_STRIBECK", "LAW_PYTHON")),
])
def test_slot_names_are_distinct_and_inside_their_array(prefix, size, exclude):
    g = _group(prefix, exclude)
    assert g, prefix
    assert len(set(g.values())) == len(g), g
    assert all(0 <= v < size for v in g.values()), (g, size)


def test_physics_blocks_fit():
    axle_end = max(_group("AX_").values())
    assert L.AX_MU + L.NLAW <= L.AX_G and L.AX_G + L.NLAW <= L.AX_PRESSURE
    assert axle_end < L.AX and 2 * L.AX <= L.VEH
    veh = _group("VEH_", ("VEH",))
    assert len(set(veh.values())) == len(veh) and all(L.VEH <= v < L.NPHYS for v in veh.values())


def test_records_in_csv_order_and_groups():
    rec = _group("REC_")
    assert sorted(rec.values()) == list(range(L.NREC))
    assert len(L.REC_COLUMNS) == L.NREC and CSV_COLUMNS == ["t", *L.REC_COLUMNS]
    assert L.REC_COLUMNS[L.REC_NORM] == "norm" and L.REC_COLUMNS[L.REC_Z1_REAR] == "z1_rear"
    cols = np.arange(L.NREC)
    assert list(cols[L.REC_X]) == [L.REC_BETA, L.REC_R]
    assert list(cols[L.REC_U]) == [L.REC_DELTA1, L.REC_DELTA2]
    assert list(cols[L.REC_FY]) == [L.REC_FY1, L.REC_FY2]
    assert list(cols[L.REC_ALPHA]) == [L.REC_ALPHA1, L.REC_ALPHA2]
    assert list(cols[L.REC_Z1]) == [L.REC_Z1_FRONT, L.REC_Z1_REAR]


def test_status_table_covers_every_code_and_events_are_bits():
    codes = _group("STATUS_")
    assert set(codes.values()) == set(L.STATUS) and L.STATUS_COMPLETED == 0
    # failures are negative; the one positive code is a success with a note (a stop rule ended the run)
    assert all(c < 0 for n, c in codes.items() if n not in ("STATUS_COMPLETED", "STATUS_STOPPED"))
    assert L.STATUS_STOPPED > 0
    assert STATUS_MESSAGES is L.STATUS_MESSAGES
    assert STATUS_MESSAGES == {c: s.summary for c, s in L.STATUS.items()}
    assert set(_group("QTY_").values()) == set(L.QUANTITIES)
    assert L.QTY_Z2 == L.QTY_Z1 + 1  # kernels write QTY_Z1 + axle
    ev = list(_group("EV_").values())
    assert len(set(ev)) == len(ev) and all(e > 0 and e & (e - 1) == 0 for e in ev)


def test_pack_physics_writes_the_named_slots():
    p = paper()
    law = Stribeck(mu_c=0.7, mu_s=1.0, v_s=2.0, delta=2.0)
    front = dataclasses.replace(p.front, carcass="rigid", g=law, pressure=Exponential(decay=1.3))
    model = SingleTrack(dataclasses.replace(p, front=front))
    ph, ids = pack_physics(model, frozen_vehicle=True)
    try:
        assert ph.shape == (L.NPHYS,) and ids == []
        for i, ax in enumerate(model.axles):
            b = L.AX * i
            assert ph[b + L.AX_C] == ax.c and ph[b + L.AX_FZ] == ax.Fz and ph[b + L.AX_SB0] == ax.sb0
            assert ph[b + L.AX_PSI] == ax.psi and ph[b + L.AX_P1] == ax.p1 and ph[b + L.AX_EPS] == ax.eps
        g = L.AX_G
        assert ph[g + L.LAW_KIND] == L.LAW_STRIBECK
        assert (ph[g + L.LAW_P1], ph[g + L.LAW_P2], ph[g + L.LAW_P3], ph[g + L.LAW_P4]) == (0.7, 1.0, 2.0, 2.0)
        assert ph[L.AX_MU + L.LAW_KIND] == L.LAW_CONSTANT
        assert ph[L.AX_PRESSURE] == L.PRESSURE_EXPONENTIAL and ph[L.AX_PRESSURE_PARAM] == 1.3
        assert ph[L.AX + L.AX_PRESSURE] == L.PRESSURE_UNIFORM
        v = model.params.vehicle
        assert (ph[L.VEH_M], ph[L.VEH_IZ], ph[L.VEH_L1], ph[L.VEH_L2], ph[L.VEH_VX]) == (v.m, v.Iz, v.l1, v.l2, v.vx)
        assert ph[L.VEH_FROZEN] == 1.0
    finally:
        release_callables(ids)


def test_control_spec_writes_the_named_slots():
    fb = StateFeedback(gain=[[1.0, 2.0], [3.0, 4.0]], delay=0.02, x_star=[0.1, 0.2], delay_initial="hold")
    c = control_spec(fb, 0.05, [0.3, 0.4], fb.x_star)
    assert c.shape == (L.NCTRL,) and c[L.CT_ON] == 1.0
    assert (c[L.CT_F11], c[L.CT_F12], c[L.CT_F21], c[L.CT_F22]) == (1.0, 2.0, 3.0, 4.0)
    assert (c[L.CT_BETA_STAR], c[L.CT_R_STAR], c[L.CT_DELAY], c[L.CT_HOLD]) == (0.1, 0.2, 0.02, 1.0)
    assert (c[L.CT_SAT], c[L.CT_BETA0], c[L.CT_R0]) == (0.05, 0.3, 0.4)
    c0 = control_spec(None, None, [0.3, 0.4], [0.5, 0.6])
    assert c0[L.CT_ON] == 0.0 and c0[L.CT_SAT] == 0.0 and (c0[L.CT_BETA_STAR], c0[L.CT_R_STAR]) == (0.5, 0.6)


_SRC = Path(singletrack.__file__).parent
_PACKED = r"(?:ph|phys|ctrl|inp|bounds|status|fstat|fault|oinfo|zinfo|hinfo|info|z_info|rec|row)"
_BARE = [
    re.compile(_PACKED + r"\[\s*-?\d+\s*\]"),             # ctrl[11], status[0]
    re.compile(_PACKED + r"\[[^\]\[]*[+-]\s*\d+\s*\]"),   # ph[b + 15], ph[48 + 6]
    re.compile(r"\b(?:fun|terms|termsl|ring)\[[^\]\[,]+,\s*\d+\s*\]"),  # terms[i, 2]
    re.compile(r"\b(?:W|Wreg|S|Sreg)\[[^\]\[,]+,[^\]\[,]+,\s*\d+\s*[,\]]"),  # W[i, th, 3, m], S[i, th, 0]
]


@pytest.mark.parametrize("path", sorted(
    [p.relative_to(_SRC).as_posix() for p in (_SRC / "schemes").glob("*.py") if p.name != "layout.py"]
    + ["control/laws.py", "simulation.py", "results.py"]))
def test_no_packed_array_is_indexed_by_a_bare_slot_number(path):
    text = (_SRC / path).read_text(encoding="utf-8")
    hits = [(n + 1, ln.strip()) for n, ln in enumerate(text.splitlines())
            if not ln.lstrip().startswith("#") and any(r.search(ln) for r in _BARE)]
    assert hits == [], hits


def test_bare_slot_scan_can_fail():
    for line in ("x = ctrl[11]", "g = ph[b + 15]", "c = terms[i, 2]", "w = Wreg[i, 0, 3, m]", "status[0] = -1",
                 "s = S[i, th, 1]", "ring[i, 1] += 1"):
        assert any(r.search(line) for r in _BARE), line


class _Probe(Scheme):
    """A scheme that records the problem it is given and stops before any step."""

    name = "probe"
    reference = "test"

    def __init__(self):
        self.seen = None

    def grid(self, problem, dt, nxi, rtol) -> Grid:
        self.seen = problem
        raise SchemeError("probe: stop")

    def stepper(self, problem, grid, buffers):  # pragma: no cover - never reached
        raise AssertionError


def test_scheme_receives_a_complete_frozen_problem():
    probe = _Probe()
    with pytest.raises(SchemeError, match="probe"):
        simulate(None, t_end=0.05, scheme=probe, saturation=0.1, z0="steady")
    p = probe.seen
    assert isinstance(p, Problem) and isinstance(p.kernel, KernelInputs)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.t_end = 2.0
    for a in (*p.kernel, p.x0, p.x_star):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[...] = 0
    # complete before the grid: initial profile, loop, breaks, time scales, saturation
    assert p.z0_values(0, np.array([0.5])).shape == (1,)
    assert p.feedback is not None and p.delay == 0.02 and p.saturation == 0.1
    assert p.breaks == ((0.02, "jump"),)
    assert np.isfinite(p.vehicle_time_scale) and p.kernel.ctrl[L.CT_SAT] == 0.1
    assert p.kernel.bounds.shape == (L.NBOUND,)

"""Every equilibrium (st.equilibria): oracle of our own, types, spectra, bad input."""

import dataclasses
import math

import numpy as np
import pytest
from scipy import optimize

from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.regional import equilibria, planar_type
from singletrack.spectra import spectrum


def _closed_form_field(p):
    """Reduced vector field with F̂ in closed form (uniform pressure, μ = g = 1, σ1 = σ2 = 0):
    F̂ = 2F_zμ[1 − (1 − e^{−a})/a] sign α, a = σ̄0|α|/μ (independent of steady.py)."""
    v = p.vehicle

    def F(t, al):
        a = t.sigma0 * t.L * abs(al)
        if a == 0.0:
            return 0.0
        return 2 * t.Fz * (1 + math.expm1(-a) / a) * math.copysign(1.0, al)

    def f(X):
        b, r = X
        F1 = F(p.front, b + v.l1 * r / v.vx)
        F2 = F(p.rear, b - v.l2 * r / v.vx)
        return np.array([-(F1 + F2) / (v.m * v.vx) - r, -(v.l1 * F1 - v.l2 * F2) / v.Iz])

    return f


def _oracle_roots(p):
    f = _closed_form_field(p)
    roots = []
    for b0 in np.linspace(-0.2, 0.2, 21):
        for r0 in np.linspace(-0.4, 0.4, 21):
            sol = optimize.root(f, [b0, r0], method="hybr", tol=1e-14)
            if sol.success and np.linalg.norm(f(sol.x)) < 1e-8 and abs(sol.x[0]) < 1.2:
                if not any(np.allclose(sol.x, q, atol=1e-9) for q in roots):
                    roots.append(sol.x)
    return sorted(roots, key=lambda x: x[1]), f


@pytest.fixture(scope="module")
def paper_set():
    return equilibria(SingleTrack(paper()), (0.0, 0.0))


def test_paper_delta0_zero_stable_and_two_symmetric_saddles(paper_set):
    E = paper_set
    assert E.success and len(E) == 3
    lo, mid, hi = E
    assert np.allclose(mid.X, 0.0, atol=1e-15) and mid.type == "stable node" and mid.full["verdict"] == "stable"
    for s in (lo, hi):
        assert s.type == "saddle" and s.full["verdict"] == "unstable" and s.full["certified"]
        assert "α* ≠ 0" in s.full["certificate"]   # the certificate's scope is said, not implied
    assert np.allclose(lo.X, -hi.X, rtol=1e-12)     # symmetric


def test_equilibria_match_closed_form_oracle(paper_set):
    roots, f = _oracle_roots(paper())
    assert len(roots) == len(paper_set) == 3
    for q, x in zip(paper_set, roots, strict=True):
        assert np.allclose(q.X, x, rtol=1e-9, atol=1e-12)
        # reduced eigenvalues against a central-difference Jacobian of the closed form (F̂'' jumps at
        # α = 0 when ε = 0: the difference quotient's error is O(h) there, hence the small h)
        h = 1e-9
        J = np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(2)])
        ev = np.sort_complex(np.linalg.eigvals(J))
        assert np.allclose(np.sort_complex(q.reduced_eigenvalues), ev, rtol=1e-5)
        assert planar_type(ev) == q.type


def _scaled_L(p, k):
    f = lambda t: dataclasses.replace(t, L=t.L / k, sigma0=t.sigma0 * k)  # noqa: E731
    return dataclasses.replace(p, front=f(p.front), rear=f(p.rear))


def test_saddle_unstable_root_full_and_reduced_agree_as_tau_z_shrinks():
    """Same reduced model (σ̄0 = σ0 L fixed), τ_z halved twice: the gap shrinks ~linearly."""
    gaps = []
    for k in (1.0, 2.0, 4.0):
        m = SingleTrack(_scaled_L(paper(), k))
        s = equilibria(m, spectra=False).of_type("saddle")[-1]
        lam_red = max(s.reduced_eigenvalues.real)
        full = spectrum(m, s.equilibrium, throw=False)
        gaps.append(abs(full.max_real - lam_red) / lam_red)
    assert gaps[0] < 2e-3
    assert gaps[0] / gaps[1] > 1.6 and gaps[1] / gaps[2] > 1.6, gaps


def test_steering_moves_and_merges_equilibria(paper_model):
    """Near its critical speed the vehicle's stable node meets a saddle at a tiny steering (a fold)."""
    E1 = equilibria(paper_model, (1e-4, 0.0), spectra=False)
    assert [p.type for p in E1] == ["saddle", "stable node", "saddle"]
    assert all(p.equilibrium.residual < 1e-6 for p in E1)
    assert not np.allclose(E1[0].X, -E1[2].X, rtol=1e-3)   # the steering breaks the symmetry
    E3 = equilibria(paper_model, (3e-4, 0.0), spectra=False)
    assert [p.type for p in E3] == ["saddle"]               # node and one saddle merged in between


def test_stribeck_non_monotone_friction(paper_model):
    from singletrack.tire.friction import Stribeck

    p = paper()
    law = Stribeck(mu_c=0.6, mu_s=1.0, v_s=3.0, delta=2.0)
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, mu=law, g=law),
                            rear=dataclasses.replace(p.rear, mu=law, g=law))
    m = SingleTrack(p)
    E = equilibria(m, spectra=False)
    assert E.success and len(E) >= 3
    for q in E:
        assert q.equilibrium.residual < 1e-6


def test_bad_input_is_a_clear_error(paper_model):
    with pytest.raises(ConfigError, match="contains at least one equilibrium"):
        equilibria(paper_model, beta=(0.5, 0.6), spectra=False)
    with pytest.raises(ConfigError, match="lo < hi"):
        equilibria(paper_model, r=(0.3, 0.1), spectra=False)
    with pytest.raises(ConfigError, match="alpha_max"):
        equilibria(paper_model, alpha_max=0.0, spectra=False)
    with pytest.raises(ConfigError, match="delta"):
        equilibria(paper_model, (math.nan, 0.0), spectra=False)


def test_handling_branch_matches_the_inverse_equilibrium_solver():
    """Each point of the δ1 branch is an equilibrium: against st.equilibrium(lateral_acceleration=...)."""
    from singletrack.regional import equilibrium_branches
    from singletrack.steady import equilibrium

    m = SingleTrack(paper().with_vx(20.0))
    B = equilibrium_branches(m, "delta1", alpha_max=0.3)
    assert len(B.branches) == 1
    b = B.branches[0]
    for k in np.linspace(0.2 * len(b.ay), 0.8 * len(b.ay), 7).astype(int):
        eq = equilibrium(m, lateral_acceleration=float(b.ay[k]))
        assert eq.U[0] == pytest.approx(b.delta1[k], rel=1e-6, abs=1e-9)
        assert eq.X[0] == pytest.approx(b.beta[k], rel=1e-6, abs=1e-9)
    # limit of handling: the stable branch ends at a fold (max δ1) with a change of type
    j = int(np.argmax(b.delta1))
    assert b.stable[j - 5] != b.stable[j + 5]
    change = np.nonzero(b.stable[1:] != b.stable[:-1])[0]
    assert np.min(np.abs(change - j)) <= 2


def test_folds_in_steering_and_pitchfork_in_speed(paper_model):
    from singletrack.reduced import critical_speed_of
    from singletrack.regional import equilibrium_branches

    B = equilibrium_branches(paper_model, "delta1", alpha_max=0.1)
    d_fold = sorted(abs(f["delta1"]) for f in B.folds)
    assert len(d_fold) == 2 and 1e-4 < d_fold[0] < 3e-4   # between the 3- and 1-equilibrium steerings above
    V = equilibrium_branches(paper_model, "vx", values=np.linspace(54.0, 62.0, 5))
    vcr = critical_speed_of(paper())
    change = [f["vx"] for f in V.folds if f["from"].startswith("stable")]
    assert change and vcr - 2.0 <= change[0] <= vcr


def test_cli_equilibria_and_phase(tmp_path):
    import json

    from click.testing import CliRunner

    from singletrack.cli import main

    r = CliRunner().invoke(main, ["equilibria", "--no-spectra", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert [e["type"] for e in d["equilibria"]] == ["saddle", "stable node", "saddle"]
    r = CliRunner().invoke(main, ["equilibria", "--no-spectra", "--r", "1:2"])
    assert r.exit_code == 2 and "contains at least one equilibrium" in r.output
    out = tmp_path / "ph"
    r = CliRunner().invoke(main, ["phase", "--n", "3", "--t-end", "1", "--no-full", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["separatrices"] == 4 and d["trajectories"]["reduced"] == 8 + 1   # border points + the paper's X0
    assert (out / "phase.png").stat().st_size > 5_000
    # phase.json is the summary (no samples); phase.nc holds every curve sample by sample
    from singletrack.regional import PhasePortrait

    summary = json.loads((out / "phase.json").read_text())
    back = PhasePortrait.load(out / "phase.nc")
    assert len(back.reduced) == 9 and len(back.separatrices) == 4
    for s, c in zip(summary["reduced"], back.reduced, strict=True):
        assert "beta" not in s and s["samples"] == len(c["beta"]) > 10
        assert s["end"] == [float(c["beta"][-1]), float(c["r"][-1])] and s["x0"] == list(c["x0"])
    assert (out / "phase.json").stat().st_size < (out / "phase.nc").stat().st_size
    r = CliRunner().invoke(main, ["phase", "--beta", "0.1:-0.1", "--out", str(out)])
    assert r.exit_code == 2 and "inverted" in r.output


def test_separatrix_is_the_basin_boundary(paper_model):
    """Reduced trajectories started just inside / outside a separatrix converge / leave."""
    from singletrack.regional import phase_portrait
    from singletrack.simulation import simulate

    P = phase_portrait(paper_model.params, n=2, t_end=0.5, full=False, starts=[(0.0, 0.0)])
    sep = P.separatrices[0]
    k = len(sep["beta"]) // 2
    pt = np.array([sep["beta"][k], sep["r"][k]])
    s = np.array(P.separatrices[0]["saddle"])
    inward = -s / np.linalg.norm(s) * 2e-3          # towards the stable node at 0
    runs = [simulate(paper_model, t_end=40.0, scheme="quasi-static", x0=pt + sgn * inward, rtol=1e-8,
                     bounds=(0.5, 2.0, 50.0)) for sgn in (1.0, -1.0)]
    assert runs[0].success and np.max(np.abs(runs[0].X[-1])) < 1e-3
    assert not runs[1].success or np.max(np.abs(runs[1].X[-1])) > 0.1


def test_portrait_field_is_the_reduced_field_under_the_law(paper_model, rng):
    """portrait.reduced_field = reduced_rhs (table) under feedback_law; a batch equals single states
    exactly, and an equilibrium's residual is that field's norm."""
    from singletrack.control.laws import feedback_law
    from singletrack.reduced import reduced_rhs
    from singletrack.regional.portrait import reduced_field

    F = np.array([[2.038, -0.458], [0.0, 0.0]])
    X = rng.normal(scale=[0.1, 0.3], size=(7, 9, 2))
    for kw in (dict(), dict(delta=(0.01, 0.0)), dict(gain=F, x_star=(0.001, 0.01), saturation=0.02)):
        f = reduced_field(paper_model, X, **kw)
        assert np.array_equal(f, np.array([[reduced_field(paper_model, x, **kw) for x in row] for row in X]))
        U = feedback_law(kw.get("delta", (0.0, 0.0)), kw.get("gain"), X, kw.get("x_star", (0.0, 0.0)),
                         kw.get("saturation"))
        assert np.array_equal(f, reduced_rhs(paper_model, X, U, force="table"))
    E = equilibria(paper_model, (0.01, 0.0), spectra=False)
    for p in E:
        assert p.equilibrium.residual == float(np.linalg.norm(reduced_rhs(paper_model, p.X, (0.01, 0.0))))

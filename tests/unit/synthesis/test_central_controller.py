"""The central (Glover-Doyle) controller at a given gamma (``central_controller``, slycot sb10fd):
checked against control.hinfsyn (sb10ad, a second implementation), continuous in the plant, with
D22 restored, refusals before slycot, and the design stage's fallback to the LMI's own controller."""
from __future__ import annotations

import control
import numpy as np
import pytest

from asedesign.errors import InputError, SolverError
from asedesign.lti import hinf_norm
from asedesign.synthesis import central_controller, closed_loop, hinf_lmi, hinf_riccati, load_compleib


def _plant(refdir, name):
    return load_compleib(refdir / "compleib" / f"{name}.mat")


@pytest.mark.parametrize("name", ["AC4", "AC8"])
def test_at_the_riccati_level_it_is_hinfsyns_controller(refdir, name):
    """hinfsyn returns the central controller at its final gamma: the same closed loop."""
    pl = _plant(refdir, name)
    ric = hinf_riccati(pl.sys, pl.nmeas, pl.ncon)
    K_ref, _, g, _ = control.hinfsyn(pl.sys, pl.nmeas, pl.ncon)
    cen = central_controller(pl.sys, pl.nmeas, pl.ncon, float(g) * (1 + 1e-9))
    assert cen.ok and cen.source == "central" and cen.order == pl.sys.nstates
    assert cen.closed_loop_hinf == pytest.approx(ric.closed_loop_hinf, rel=1e-5)
    # the controllers' frequency responses agree where the loop is shaped (not only the norms)
    w = np.logspace(-2, 2, 7)
    r1 = np.array([cen.controller(1j * x) for x in w])
    r2 = np.array([K_ref(1j * x) for x in w])
    assert np.max(np.abs(r1 - r2)) <= 1e-4 * np.max(np.abs(r2))


def test_backed_off_level_certified_and_below_the_level(refdir):
    pl = _plant(refdir, "AC8")
    g_opt = hinf_riccati(pl.sys, pl.nmeas, pl.ncon).gamma
    for f in (1.003, 1.2, 2.0):
        cen = central_controller(pl.sys, pl.nmeas, pl.ncon, f * g_opt, gamma_opt=g_opt)
        assert cen.gamma_opt == g_opt and cen.gamma == pytest.approx(f * g_opt)
        assert np.max(cen.closed_loop_poles.real) < 0
        assert g_opt * (1 - 1e-6) <= cen.closed_loop_hinf <= f * g_opt * (1 + 1e-3)
        # the certificate by a second method: the closed loop rebuilt here, norm by the Hamiltonian test
        assert hinf_norm(closed_loop(pl.sys, cen.controller, pl.nmeas, pl.ncon)).value == pytest.approx(
            cen.closed_loop_hinf, rel=1e-6)


def test_continuous_in_the_plant(refdir):
    """A 1e-12 relative change of A changes the central controller's closed loop at 1e-9 -- the property
    the design relies on (the LMI's reconstruction is not continuous: docs/pipeline.md)."""
    pl = _plant(refdir, "AC8")
    g = 1.003 * hinf_riccati(pl.sys, pl.nmeas, pl.ncon).gamma
    A, B, C, D = (np.asarray(m) for m in (pl.sys.A, pl.sys.B, pl.sys.C, pl.sys.D))
    rng = np.random.default_rng(0)
    P2 = control.ss(A * (1 + 1e-12 * rng.standard_normal(A.shape)), B, C, D)
    c1 = central_controller(pl.sys, pl.nmeas, pl.ncon, g)
    c2 = central_controller(P2, pl.nmeas, pl.ncon, g)
    assert c2.closed_loop_hinf == pytest.approx(c1.closed_loop_hinf, rel=1e-8)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(c2.controller.A)),
                       np.sort_complex(np.linalg.eigvals(c1.controller.A)), rtol=1e-6)


def test_d22_is_removed_and_restored(refdir):
    pl = _plant(refdir, "AC8")
    A, B, C, D = (np.array(m, dtype=float) for m in (pl.sys.A, pl.sys.B, pl.sys.C, pl.sys.D))
    D[-pl.nmeas:, -pl.ncon:] = 0.3
    P = control.ss(A, B, C, D)
    g = 1.05 * hinf_lmi(P, pl.nmeas, pl.ncon).gamma_opt
    cen = central_controller(P, pl.nmeas, pl.ncon, g)
    assert cen.ok and cen.closed_loop_hinf <= g * (1 + 1e-3)


def test_below_the_optimum_is_a_solver_error(refdir):
    pl = _plant(refdir, "AC4")
    g_opt = hinf_riccati(pl.sys, pl.nmeas, pl.ncon).gamma
    with pytest.raises(SolverError):
        central_controller(pl.sys, pl.nmeas, pl.ncon, 0.8 * g_opt)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True, "1"])
def test_bad_gamma_named(refdir, bad):
    pl = _plant(refdir, "AC4")
    with pytest.raises(InputError) as e:
        central_controller(pl.sys, pl.nmeas, pl.ncon, bad)
    assert e.value.name == "gamma"


def test_singular_plant_refused_and_the_stage_keeps_the_lmi_controller(refdir):
    """HE1 (D21 = 0) is not regular: refused before slycot; the design stage then delivers the LMI's own
    reconstruction and says why."""
    from asedesign.pipeline.stages import _central_at_lmi_level
    from asedesign.synthesis.lmi import HinfResult  # noqa: F401 - the type the stage returns

    pl = _plant(refdir, "HE1")
    with pytest.raises(InputError) as e:
        central_controller(pl.sys, pl.nmeas, pl.ncon, 1.0)
    assert e.value.name == "P.D21"

    class GP:  # the generalized-plant fields the stage reads
        sys, nmeas, ncon = pl.sys, pl.nmeas, pl.ncon

    res = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    out, own = _central_at_lmi_level(GP, res)
    assert out is res and own["delivered"] and "D21" in own["central_refused"]


def test_stage_delivers_the_central_controller_on_a_regular_plant(refdir):
    from asedesign.pipeline.stages import _central_at_lmi_level

    pl = _plant(refdir, "AC8")

    class GP:
        sys, nmeas, ncon = pl.sys, pl.nmeas, pl.ncon

    res = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    out, own = _central_at_lmi_level(GP, res)
    assert out.source == "central" and not own["delivered"] and own["source"] == res.source
    assert out.gamma == res.gamma and out.gamma_opt <= res.gamma_opt
    assert out.closed_loop_hinf <= res.gamma * (1 + 1e-3)
    assert hinf_norm(closed_loop(pl.sys, out.controller, pl.nmeas, pl.ncon)).value == pytest.approx(
        out.closed_loop_hinf, rel=1e-6)

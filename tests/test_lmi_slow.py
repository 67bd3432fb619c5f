"""Slow: COMPleib plants that only the newer reconstruction paths deliver (benchmarks/lmi.md)."""
from __future__ import annotations

import numpy as np
import pytest

from asedesign.synthesis import hinf_lmi, load_compleib

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["TG1", "TF2", "HF2D18"])
def test_formerly_failing_plants_certified_within_one_percent(refdir, name):
    """Every back-off SDP of these plants ends in a Clarabel solver_error; the closed-form
    reconstruction from the gamma level delivers."""
    pl = load_compleib(refdir / "compleib" / f"{name}.mat")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok
    assert np.max(r.closed_loop_poles.real) < 0
    assert r.closed_loop_hinf <= r.gamma * (1 + 1e-3)
    assert r.closed_loop_hinf <= 1.01 * r.gamma_opt


def test_strict_margin_last_resort_is_honest(refdir):
    """WEC1: only the re-solve with a larger strictness margin reconstructs; the delivered bound is
    certified, and gamma_opt stays the optimum of the gamma minimisation (the price shows)."""
    pl = load_compleib(refdir / "compleib" / "WEC1.mat")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok
    assert r.closed_loop_hinf <= r.gamma * (1 + 1e-3)
    assert r.gamma >= r.gamma_opt
    assert abs(r.gamma_opt - 3.504) <= 5e-3 * 3.504  # optimum of the bounded LMI (benchmark)

"""The direct Clarabel boundary (used by the tuning's step QPs): statuses mapped, solution checked."""
import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from asedesign.errors import InputError
from asedesign.solvers import SolverStatus, solve_clarabel


def test_box_qp_solution_and_kkt():
    # min 0.5 (x1^2 + x2^2) - x1 - 2 x2  s.t.  x <= 0.5: solution (0.5, 0.5), multipliers (0.5, 1.5)
    P = sp.csc_array(np.eye(2))
    q = np.array([-1.0, -2.0])
    A = sp.csc_array(np.eye(2))
    b = np.array([0.5, 0.5])
    sol = solve_clarabel(P, q, A, b, [clarabel.NonnegativeConeT(2)])
    assert sol.info.status is SolverStatus.OPTIMAL and sol.info.raw_status == "Solved"
    assert sol.info.solver == "CLARABEL" and sol.info.iterations >= 1
    assert np.allclose(sol.x, [0.5, 0.5], atol=1e-7)
    # stationarity P x + q + A' z = 0: the certificate, not the status
    assert np.allclose(P @ sol.x + q + A.T @ sol.z, 0.0, atol=1e-7)
    assert np.allclose(sol.z, [0.5, 1.5], atol=1e-6)


def test_infeasible_is_reported_not_solved():
    # x <= -1 and -x <= -1 (x >= 1)
    A = sp.csc_array(np.array([[1.0], [-1.0]]))
    sol = solve_clarabel(sp.csc_array((1, 1)), np.zeros(1), A, np.array([-1.0, -1.0]), [clarabel.NonnegativeConeT(2)])
    assert sol.info.status is SolverStatus.INFEASIBLE and not sol.info.ok


def test_unknown_setting_named():
    with pytest.raises(InputError, match="not_a_setting"):
        solve_clarabel(sp.csc_array(np.eye(1)), np.zeros(1), sp.csc_array(np.eye(1)), np.ones(1),
                       [clarabel.NonnegativeConeT(1)], not_a_setting=1)

"""The one solver boundary: every call into cvxpy or CasADi goes through here.

Like cvxpy's status map, solver-specific statuses are mapped to one enum,
:class:`SolverStatus`, while the raw status string, the iteration count and the wall time
are kept in :class:`SolveInfo`. A status alone is never trusted by the callers: each stage
checks a certificate of its own (closed-loop poles, an H-infinity norm by a second
method, a Newton residual) before it returns a design.
"""
from __future__ import annotations

import enum
import functools
import logging
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .errors import InputError

__all__ = [
    "SolverStatus",
    "SolveInfo",
    "NlpResult",
    "solve_cvxpy",
    "SDP_SOLVERS",
    "sdp_solvers",
    "check_sdp_solver",
    "solve_casadi_nlp",
    "solve_casadi_nlsq",
]

log = logging.getLogger(__name__)


class SolverStatus(enum.Enum):
    """Solver-independent outcome of a numerical solve."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    MAX_ITERATIONS = "max_iterations"
    NUMERICAL_ERROR = "numerical_error"
    CERTIFICATE_FAILED = "certificate_failed"
    FAILED = "failed"

    @property
    def ok(self) -> bool:
        """True for OPTIMAL and OPTIMAL_INACCURATE."""
        return self in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE)


@dataclass(frozen=True)
class SolveInfo:
    """What a solver said and how long it took.

    Attributes
    ----------
    solver : str
        Solver name (e.g. ``"CLARABEL"``, ``"ipopt"``).
    status : SolverStatus
        Mapped status.
    raw_status : str
        The solver's own status string.
    iterations : int or None
        Iteration count where the solver reports one.
    solve_s : float
        Wall time of the solve [s].
    message : str
        Extra detail (e.g. why a certificate failed).
    """

    solver: str
    status: SolverStatus
    raw_status: str
    iterations: int | None
    solve_s: float
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status.ok

    def to_dict(self) -> dict:
        return {
            "solver": self.solver,
            "status": self.status.value,
            "raw_status": self.raw_status,
            "iterations": self.iterations,
            "solve_s": self.solve_s,
            "message": self.message,
        }


_CVXPY_MAP = {
    "optimal": SolverStatus.OPTIMAL,
    "optimal_inaccurate": SolverStatus.OPTIMAL_INACCURATE,
    "infeasible": SolverStatus.INFEASIBLE,
    "infeasible_inaccurate": SolverStatus.INFEASIBLE,
    "unbounded": SolverStatus.UNBOUNDED,
    "unbounded_inaccurate": SolverStatus.UNBOUNDED,
    "user_limit": SolverStatus.MAX_ITERATIONS,
    "solver_error": SolverStatus.NUMERICAL_ERROR,
}


# cvxpy solvers with a positive-semidefinite cone (the LMI synthesis needs one)
SDP_SOLVERS = ("CLARABEL", "SCS", "CVXOPT", "SDPA", "MOSEK", "COPT")


def sdp_solvers() -> list[str]:
    """Installed cvxpy solvers that accept PSD-cone (SDP) constraints, in :data:`SDP_SOLVERS` order."""
    return list(_installed_sdp_solvers())


@functools.lru_cache(maxsize=1)
def _installed_sdp_solvers() -> tuple:
    # cvxpy.installed_solvers() imports every solver module (~30 ms a call, measured); the set of
    # installed solvers does not change within a process
    import cvxpy as cp

    inst = set(cp.installed_solvers())
    return tuple(s for s in SDP_SOLVERS if s in inst)


def check_sdp_solver(solver) -> str:
    """The upper-case name of an installed SDP-capable cvxpy solver; ``InputError`` otherwise."""
    name = str(solver).upper() if isinstance(solver, str) else solver
    if not isinstance(name, str) or name not in SDP_SOLVERS:
        raise InputError("solver", solver, f"must be a cvxpy solver with a PSD cone, one of {list(SDP_SOLVERS)}"
                         " (LP/QP solvers such as SCIPY, HIGHS, OSQP cannot solve LMIs)")
    if name not in sdp_solvers():
        raise InputError("solver", solver, f"is not installed; installed SDP solvers: {sdp_solvers()}")
    return name


def solve_cvxpy(problem, *, solver: str = "CLARABEL", verbose: bool = False, **options) -> SolveInfo:
    """Solve a ``cvxpy.Problem`` and map its status.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem (solved in place; variable values are set by cvxpy).
    solver : str, optional
        Any installed conic solver name (``"CLARABEL"`` by default, ``"SCS"``, ...).
    verbose : bool, optional
        Pass-through to cvxpy.
    **options
        Solver options passed to ``problem.solve``.

    Returns
    -------
    SolveInfo
    """
    import cvxpy as cp

    solver = solver.upper()
    if solver not in cp.installed_solvers():
        raise InputError("solver", solver, f"must be one of the installed cvxpy solvers {cp.installed_solvers()}")
    t0 = time.perf_counter()
    raw = "solver_error"
    message = ""
    try:
        problem.solve(solver=solver, verbose=verbose, **options)
        raw = str(problem.status)
    except cp.error.SolverError as exc:  # solver crashed or gave up
        message = str(exc)
    elapsed = time.perf_counter() - t0
    iters = None
    stats = getattr(problem, "solver_stats", None)
    if stats is not None and getattr(stats, "num_iters", None) is not None:
        iters = int(stats.num_iters)
    status = _CVXPY_MAP.get(raw, SolverStatus.FAILED)
    log.debug("cvxpy/%s: %s in %.3f s (%s iterations)", solver, raw, elapsed, iters)
    return SolveInfo(solver, status, raw, iters, elapsed, message)


_CLARABEL_MAP = {
    "Solved": SolverStatus.OPTIMAL,
    "AlmostSolved": SolverStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolverStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolverStatus.INFEASIBLE,
    "DualInfeasible": SolverStatus.UNBOUNDED,
    "AlmostDualInfeasible": SolverStatus.UNBOUNDED,
    "MaxIterations": SolverStatus.MAX_ITERATIONS,
    "MaxTime": SolverStatus.MAX_ITERATIONS,
    "NumericalError": SolverStatus.NUMERICAL_ERROR,
    "InsufficientProgress": SolverStatus.NUMERICAL_ERROR,
}


@dataclass(frozen=True, eq=False)
class ConicSolution:
    """Primal ``x`` and dual ``z`` of a problem solved by :func:`solve_clarabel` (``None`` when absent)."""

    info: SolveInfo
    x: np.ndarray | None
    z: np.ndarray | None


def solve_clarabel(P, q, A, b, cones, **settings) -> ConicSolution:
    """Solve ``min 0.5 x'Px + q'x  s.t.  A x + s = b, s in cones`` with Clarabel directly.

    For small problems solved many times (the tuning's step QPs), where cvxpy's canonicalisation
    per solve costs more than the solve: the caller builds Clarabel's data (``P`` upper triangular,
    CSC) itself. ``cones`` is a list of Clarabel cone objects; ``settings`` are set on
    ``clarabel.DefaultSettings`` (``verbose`` is off unless given). Status mapped like
    :func:`solve_cvxpy` (``"Solved"`` -> optimal, ``"AlmostSolved"`` -> optimal_inaccurate, ...).
    """
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    for k, v in settings.items():
        if not hasattr(st, k):
            raise InputError("settings", k, "is not a Clarabel setting")
        setattr(st, k, v)
    t0 = time.perf_counter()
    sol = clarabel.DefaultSolver(P, q, A, b, cones, st).solve()
    raw = str(sol.status)
    info = SolveInfo("CLARABEL", _CLARABEL_MAP.get(raw, SolverStatus.FAILED), raw, int(sol.iterations),
                     time.perf_counter() - t0, "")
    x = None if sol.x is None else np.asarray(sol.x, float)
    z = None if sol.z is None else np.asarray(sol.z, float)
    return ConicSolution(info, x, z)


_IPOPT_MAP = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Solved_To_Acceptable_Level": SolverStatus.OPTIMAL_INACCURATE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Restoration_Failed": SolverStatus.NUMERICAL_ERROR,
    "Error_In_Step_Computation": SolverStatus.NUMERICAL_ERROR,
    "Invalid_Number_Detected": SolverStatus.NUMERICAL_ERROR,
    "Diverging_Iterates": SolverStatus.UNBOUNDED,
    "Search_Direction_Becomes_Too_Small": SolverStatus.OPTIMAL_INACCURATE,
}


def _map_casadi_status(solver: str, stats: Mapping[str, Any]) -> tuple[SolverStatus, str]:
    raw = str(stats.get("return_status", "unknown"))
    if raw in _IPOPT_MAP:
        return _IPOPT_MAP[raw], raw
    success = bool(stats.get("success", False))
    if success:
        return SolverStatus.OPTIMAL, raw
    low = raw.lower()
    if "infeasib" in low:
        return SolverStatus.INFEASIBLE, raw
    if "max" in low and "iter" in low:
        return SolverStatus.MAX_ITERATIONS, raw
    return SolverStatus.FAILED, raw


@dataclass(frozen=True, eq=False)
class NlpResult:
    """Result of a CasADi NLP solve.

    Attributes
    ----------
    x : numpy.ndarray
        Primal solution (in the solver's variables).
    f : float
        Objective at ``x``.
    g : numpy.ndarray
        Constraint values at ``x``.
    lam_g : numpy.ndarray
        Constraint multipliers.
    info : SolveInfo
        Status, raw status, iterations, time.
    """

    x: np.ndarray
    f: float
    g: np.ndarray
    lam_g: np.ndarray
    info: SolveInfo


def solve_casadi_nlp(
    nlp: Mapping[str, Any],
    x0,
    *,
    lbx=-np.inf,
    ubx=np.inf,
    lbg=None,
    ubg=None,
    p=None,
    solver: str = "ipopt",
    options: Mapping[str, Any] | None = None,
) -> NlpResult:
    """Solve ``min f(x) s.t. lbg <= g(x) <= ubg, lbx <= x <= ubx`` with CasADi.

    Parameters
    ----------
    nlp : mapping
        CasADi NLP dict with keys ``"x"``, ``"f"`` and optionally ``"g"``, ``"p"``.
    x0 : array_like
        Initial guess.
    lbx, ubx, lbg, ubg : array_like or float, optional
        Bounds.
    p : array_like, optional
        Parameter values.
    solver : str, optional
        CasADi NLP plugin (``"ipopt"``, ``"sqpmethod"``, ...).
    options : mapping, optional
        Plugin options. For IPOPT, printing is silenced unless ``options`` says otherwise.

    Returns
    -------
    NlpResult
    """
    import casadi as ca

    opts: dict[str, Any] = {}
    if solver == "ipopt":
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    elif solver == "sqpmethod":
        opts = {"print_time": False, "print_header": False, "print_iteration": False}
    opts.update(dict(options or {}))
    S = ca.nlpsol("asedesign_nlp", solver, dict(nlp), opts)
    args: dict[str, Any] = {"x0": np.asarray(x0, dtype=float), "lbx": lbx, "ubx": ubx}
    if lbg is not None:
        args["lbg"] = lbg
    if ubg is not None:
        args["ubg"] = ubg
    if p is not None:
        args["p"] = p
    t0 = time.perf_counter()
    try:
        sol = S(**args)
        stats = S.stats()
        status, raw = _map_casadi_status(solver, stats)
        x = np.asarray(sol["x"]).ravel()
        f = float(sol["f"])
        g = np.asarray(sol["g"]).ravel()
        lam = np.asarray(sol["lam_g"]).ravel()
        message = ""
    except RuntimeError as exc:
        stats = {}
        status, raw = SolverStatus.NUMERICAL_ERROR, "exception"
        x = np.full(np.size(x0), np.nan)
        f, g, lam = float("nan"), np.array([]), np.array([])
        message = str(exc)
    elapsed = time.perf_counter() - t0
    iters = stats.get("iter_count") if isinstance(stats, dict) else None
    info = SolveInfo(solver, status, raw, None if iters is None else int(iters), elapsed, message)
    log.debug("casadi/%s: %s in %.3f s", solver, raw, elapsed)
    return NlpResult(x=x, f=f, g=g, lam_g=lam, info=info)


def solve_casadi_nlsq(
    x,
    residual,
    x0,
    *,
    g=None,
    lbg=None,
    ubg=None,
    lbx=-np.inf,
    ubx=np.inf,
    p=None,
    p_value=None,
    solver: str = "ipopt",
    gauss_newton: bool = True,
    options: Mapping[str, Any] | None = None,
) -> NlpResult:
    """Nonlinear least squares ``min 0.5*||r(x)||^2`` in CasADi.

    With ``gauss_newton=True`` (default) the exact Gauss-Newton Hessian ``J^T J`` of the
    residual is supplied to IPOPT (``hess_lag`` option); otherwise IPOPT uses the exact
    Hessian of the Lagrangian.

    Parameters
    ----------
    x : casadi.MX or casadi.SX
        Decision variables (column vector).
    residual : casadi expression
        Residual vector r(x) (real).
    x0 : array_like
        Initial guess.
    g, lbg, ubg : optional
        Constraints.
    p, p_value : optional
        Symbolic parameter and its value.

    Returns
    -------
    NlpResult
    """
    import casadi as ca

    f = 0.5 * ca.sumsqr(residual)
    nlp: dict[str, Any] = {"x": x, "f": f}
    if g is not None:
        nlp["g"] = g
    if p is not None:
        nlp["p"] = p
    opts = dict(options or {})
    if gauss_newton and solver == "ipopt":
        sigma = ca.MX.sym("sigma") if isinstance(x, ca.MX) else ca.SX.sym("sigma")
        lam = (ca.MX if isinstance(x, ca.MX) else ca.SX).sym("lam", 0 if g is None else g.numel())
        J = ca.jacobian(residual, x)
        H = sigma * ca.mtimes(J.T, J)
        inputs = [x] + ([p] if p is not None else [ca.MX.sym("p", 0) if isinstance(x, ca.MX) else ca.SX.sym("p", 0)]) + [sigma, lam]
        hess = ca.Function("nlp_hess_l", inputs, [ca.triu(H)], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        opts["hess_lag"] = hess
    return solve_casadi_nlp(nlp, x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p_value, solver=solver, options=opts)

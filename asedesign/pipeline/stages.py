"""The stages of the design chain as pure functions returning typed, frozen results.

Each function takes the results of the stages before it and returns one frozen dataclass; none
reads or writes files or the cache (the runner, :mod:`asedesign.pipeline.design`, does). The
results of the cached stages convert to and from a flat dict of arrays (``to_arrays`` /
``from_arrays``, what the cache stores) and to and from a digest-checked ``.npz`` file
(``to_npz`` / ``from_npz``). Stages 1-4 (structure, GAFs, RFA, plant) are shared by the design, the
Monte-Carlo study (:func:`asedesign.pipeline.robustness.evaluate_case`) and the root locus
(:func:`asedesign.wing.plant.problem_root_locus`).

========== ==================================== =======================
stage      function                             result
========== ==================================== =======================
structure  :func:`structure_stage`              :class:`Structure`
gaf        :func:`gaf_stage`                    :class:`GafStage`
rfa        :func:`rfa_stage`                    :class:`RfaFit`
plant      :func:`plant_stage`                  :class:`Plant`
synthesis  :func:`synthesis_stage`              :class:`Synthesis`
reduction  :func:`reduction_stage`              :class:`Reduction`
delay      :func:`delay_stage`                  :class:`DelayStudy`

tuning     :func:`tuning_stage`                 :class:`Tuning`
========== ==================================== =======================

Cached results read back are re-certified before anything is reported about them
(:func:`certify_synthesis`, :func:`certify_reduction`, :func:`certify_tuning`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .._arrays import readonly, set_array
from ..errors import InputError
from .cache import READ_ERRORS, atomic_write_bytes, content_digest, npz_bytes, read_npz

__all__ = ["Structure", "GafStage", "RfaFit", "Plant", "Synthesis", "Reduction", "DelayStudy", "SimCurve",
           "structure_stage", "gaf_stage", "rfa_stage", "plant_stage", "flutter_speeds", "synthesis_stage",
           "reduction_stage", "delay_stage", "delay_simulations", "SIMULATIONS", "Tuning", "tuning_stage", "certify_tuning", "check_speed_poles", "certify_synthesis", "certify_reduction",
           "json_default"]

_FILE_FORMAT = "asedesign-stage-1"


def json_default(obj):
    """``json.dumps`` default for numpy scalars and arrays."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    return str(obj)


def _json_array(d: Mapping) -> np.ndarray:
    return np.asarray(json.dumps(d, default=json_default))


def _json_of(arr: Mapping[str, np.ndarray], name: str = "summary_json") -> dict:
    out = json.loads(str(arr[name]))
    if not isinstance(out, dict):
        raise ValueError(f"{name} is not a JSON object")
    return out


class _NpzIO:
    """``to_npz`` / ``from_npz`` from ``to_arrays`` / ``from_arrays``: the file holds the arrays, a
    format version and a SHA-256 digest of its contents (checked on reading)."""

    def to_arrays(self) -> dict:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def to_npz(self, path) -> None:
        """Write the result to ``path`` atomically, with its format version and digest."""
        arrs = {k: np.asarray(v) for k, v in self.to_arrays().items()}
        arrs["__format__"] = np.asarray(_FILE_FORMAT)
        arrs["__digest__"] = np.asarray(content_digest(arrs, type(self).__name__))
        atomic_write_bytes(Path(path), npz_bytes(arrs))

    @classmethod
    def from_npz(cls, path, **context):
        """Read a file written by :meth:`to_npz`; a damaged or edited file is an InputError."""
        try:
            arr = read_npz(path)
            ok = (str(arr.get("__format__", "")) == _FILE_FORMAT
                  and str(arr.get("__digest__", "")) == content_digest(arr, cls.__name__))
            arr.pop("__digest__", None)
            arr.pop("__format__", None)
            if not ok:
                raise InputError(str(path), "digest", f"is not an intact {cls.__name__} file (damaged or edited)")
            return cls.from_arrays(arr, **context)
        except READ_ERRORS as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(str(path), type(exc).__name__, f"is not a readable {cls.__name__} file ({exc})") from None


def _mats(arr: Mapping[str, np.ndarray]) -> tuple:
    A, B, C, D = (np.atleast_2d(np.asarray(arr[k], dtype=float)) for k in "ABCD")
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(f"inconsistent controller shapes {A.shape}, {B.shape}, {C.shape}, {D.shape}")
    if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
        raise ValueError("controller matrices are not finite")
    return A, B, C, D


def _ss(mats):
    import control

    return control.ss(*mats)


# ---------------------------------------------------------------------------------------------
# 1. structure
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Structure(_NpzIO):
    """Beam model and normal modes (stage 1).

    Attributes
    ----------
    model : asedesign.structure.BeamModel
    modes : asedesign.structure.Modes
    """

    model: Any
    modes: Any

    def to_arrays(self) -> dict:
        m = self.modes
        return {f: getattr(m, f) for f in m.__dataclass_fields__}

    @classmethod
    def from_arrays(cls, arr, *, problem) -> "Structure":
        from ..structure import assemble_beam
        from ..structure.model import Modes

        model = assemble_beam(problem.beam, problem.planform.semispan, chord=problem.planform.chord)
        modes = Modes(**{f: arr[f] for f in Modes.__dataclass_fields__})
        if modes.shapes.shape[0] != model.n_dof_total:
            raise ValueError(f"mode shapes have {modes.shapes.shape[0]} DOFs, the beam {model.n_dof_total}")
        return cls(model, modes)

    def summary(self, problem) -> dict:
        return {"frequencies_hz": self.modes.frequencies_hz.tolist(), "mode_types": list(self.modes.mode_types),
                "n_elements": problem.beam.n_elements}


def structure_stage(problem, n_modes: int | None = None) -> Structure:
    """Beam model and ``n_modes`` normal modes of ``problem`` (default ``problem.aero.n_modes``)."""
    from ..coupling.gaf import structural_modes

    return Structure(*structural_modes(problem, n_modes))


# ---------------------------------------------------------------------------------------------
# 2. GAFs
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GafStage(_NpzIO):
    """The modal GAFs (stage 2); ``gafs`` carries the stage-1 modes.

    Attributes
    ----------
    gafs : asedesign.coupling.GafSet
    """

    gafs: Any

    def to_arrays(self) -> dict:
        g = self.gafs
        M_wc = g.M_wc if g.M_wc is not None else np.zeros((g.n_modes, 0))
        return {"k": g.k, "Q": g.Q, "M_wc": M_wc, "b_ref": g.b_ref}

    @classmethod
    def from_arrays(cls, arr, *, problem, modes) -> "GafStage":
        from ..coupling.gafset import GafSet

        k, Q, M_wc = np.asarray(arr["k"]), np.asarray(arr["Q"]), np.asarray(arr["M_wc"])
        n, ns = modes.n_modes, M_wc.shape[1] if M_wc.ndim == 2 else -1
        surfaces = tuple(s.name for s in problem.surfaces)
        if Q.shape != (k.size, n, n + ns) or M_wc.shape != (n, ns) or ns not in (0, len(surfaces)):
            raise ValueError(f"GAF shapes Q {Q.shape}, M_wc {M_wc.shape} do not fit {n} modes, {len(surfaces)} surfaces")
        return cls(GafSet(k=k, Q=Q, b_ref=float(arr["b_ref"]), n_modes=n, surfaces=surfaces if ns else (),
                          mach=problem.flight.mach, modes=modes, M_wc=M_wc, model=problem.aero.model))

    def summary(self, problem, key: str, cached: bool) -> dict:
        g = self.gafs
        return {"n_k": int(g.k.size), "k_max": float(g.k[-1]), "b_ref_m": g.b_ref, "model": problem.aero.model,
                "cache_key": key, "cached": cached}


def gaf_stage(problem, structure: Structure) -> GafStage:
    """DLM (or strip-theory) GAFs of ``problem`` projected on the stage-1 modes."""
    from ..coupling.gaf import gaf_set

    g = gaf_set(problem, progress=False)
    return GafStage.from_arrays(GafStage(g).to_arrays(), problem=problem, modes=structure.modes)


# ---------------------------------------------------------------------------------------------
# 3. RFA
# ---------------------------------------------------------------------------------------------
_RFA_MATS = ("A0", "A1", "A2", "D", "E", "R")


@dataclass(frozen=True, eq=False)
class RfaFit(_NpzIO):
    """The minimum-state RFA of eq. (31) (stage 3): what the plant needs and the fit quality.

    Attributes
    ----------
    A0, A1, A2, D, E : ndarray
        Matrices of eq. (31) [-].
    R : ndarray (n_states,)
        Non-dimensional lag roots [-].
    b_ref : float
        Reference semi-chord [m].
    n_modes : int
    rms_error, max_error : float
        Normalised fit errors [-].
    solve_s : float
        Fit time [s].
    status, raw_status : str
        Solver status of the fit.
    result : RfaResult or None
        The full fit record when computed in this process (None when read back).
    """

    A0: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    D: np.ndarray
    E: np.ndarray
    R: np.ndarray
    b_ref: float
    n_modes: int
    rms_error: float
    max_error: float
    solve_s: float
    status: str
    raw_status: str
    result: Any = field(default=None, repr=False)

    def __post_init__(self):
        for f in _RFA_MATS:
            set_array(self, f, readonly(getattr(self, f), name=f"rfa.{f}"))
        n = self.R.size
        if self.D.shape[1:] != (n,) or self.E.shape[0] != n or not (self.A0.shape == self.A1.shape == self.A2.shape):
            raise InputError("rfa", {f: getattr(self, f).shape for f in _RFA_MATS}, "inconsistent RFA shapes")

    @property
    def n_states(self) -> int:
        """Lag states [-]."""
        return int(self.R.size)

    def to_arrays(self) -> dict:
        return {**{f: getattr(self, f) for f in _RFA_MATS}, "b_ref": self.b_ref, "rms_error": self.rms_error,
                "max_error": self.max_error, "solve_s": self.solve_s, "status": self.status,
                "raw_status": self.raw_status}

    @classmethod
    def from_arrays(cls, arr, *, n_modes: int) -> "RfaFit":
        return cls(**{f: arr[f] for f in _RFA_MATS}, b_ref=float(arr["b_ref"]), n_modes=int(n_modes),
                   rms_error=float(arr["rms_error"]), max_error=float(arr["max_error"]),
                   solve_s=float(arr["solve_s"]), status=str(arr["status"]), raw_status=str(arr["raw_status"]))

    def summary(self, n_lags: int, cached: bool) -> dict:
        return {"n_lags": n_lags, "rms_error": self.rms_error, "max_error": self.max_error,
                "lag_roots": self.R.tolist(), "solve_s": self.solve_s, "status": self.status,
                "raw_status": self.raw_status, "cached": cached}


def rfa_stage(gafs, n_lags: int, *, a2: bool = True) -> RfaFit:
    """Minimum-state RFA with ``n_lags`` lags of the GAFs ``gafs`` (a GafSet)."""
    from ..rfa.minimum_state import fit_minimum_state
    from ..rfa.model import GafData

    r = fit_minimum_state(GafData(gafs.k, gafs.Q, gafs.b_ref, gafs.n_modes), n_lags, a2=a2)
    return RfaFit(A0=r.A0, A1=r.A1, A2=r.A2, D=r.D, E=r.E, R=r.R, b_ref=r.b_ref, n_modes=gafs.n_modes,
                  rms_error=float(r.rms_error), max_error=float(r.max_error), solve_s=float(r.solve_s),
                  status=r.info.status.value, raw_status=str(r.info.raw_status), result=r)


# ---------------------------------------------------------------------------------------------
# 4. plant and open-loop flutter
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Plant:
    """State-space aeroelastic plant (eqs. 33-43) and its root locus (stage 4).

    Attributes
    ----------
    data : AeroelasticData
    system : AeroelasticSystem
    root_locus : RootLocus or None
        Tracked roots over speed (None when no speeds were asked).
    n_states_actuators : int
        States of the actuator block (eq. 39) [-] (0 without actuators).
    n_states_pade : int
        States of the Pade approximation of the design delay [-].
    """

    data: Any
    system: Any
    root_locus: Any = None
    n_states_actuators: int = 0
    n_states_pade: int = 0

    def summary(self) -> dict:
        fl = None if self.root_locus is None else self.root_locus.flutter
        n = self.data.nstates
        return {
            "n_states_aeroelastic": n,
            "n_states_actuators": self.n_states_actuators,
            "n_states_pade": self.n_states_pade,
            "n_states_total": n + self.n_states_actuators + self.n_states_pade,
            "flutter_speed_m_s": None if fl is None else fl.speed_m_s,
            "flutter_frequency_hz": None if fl is None else fl.frequency_hz,
            "crossings": [] if self.root_locus is None else [c.__dict__ for c in self.root_locus.crossings],
        }


def flutter_speeds(design_speed: float) -> np.ndarray:
    """The design's root-locus speed grid [m/s]: 160 speeds from 1 to max(40, 1.5 V_d)."""
    return np.linspace(1.0, max(40.0, 1.5 * design_speed), 160)


def plant_stage(problem, structure: Structure, gafs, rfa, *, speeds=None, rho: float | None = None,
                actuators=None, pade_order: int = 0) -> Plant:
    """Aeroelastic state space of ``problem`` from its modes, GAFs and RFA; the root locus over
    ``speeds`` [m/s] at ``rho`` [kg/m^3] (default ``problem.flight.rho``) when given."""
    from ..plant import build_aeroelastic, root_locus
    from ..wing.plant import aeroelastic_data

    data = aeroelastic_data(problem, structure.model, structure.modes, gafs, rfa)
    system = build_aeroelastic(data)
    rl = None if speeds is None else root_locus(system, speeds, problem.flight.rho if rho is None else rho)
    n_act = 0 if actuators is None else int(actuators.nstates)
    return Plant(data=data, system=system, root_locus=rl, n_states_actuators=n_act, n_states_pade=2 * int(pade_order))


# ---------------------------------------------------------------------------------------------
# 6. H-infinity synthesis
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _ControllerRecord(_NpzIO):
    """A controller ``u = K y`` (matrices) and the JSON-able record the report states about it;
    :attr:`REQUIRED` are the summary keys a record read back from disk must have."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    summary: dict
    result: Any = field(default=None, repr=False)
    inputs: tuple = ()
    outputs: tuple = ()

    REQUIRED = ()

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    @property
    def controller(self):
        """``control.StateSpace`` of the controller (named signals when :attr:`inputs` /
        :attr:`outputs` are set: the measurements in, the actuator commands out)."""
        import control

        kw = {}
        if len(self.inputs) == self.B.shape[1]:
            kw["inputs"] = list(self.inputs)
        if len(self.outputs) == self.C.shape[0]:
            kw["outputs"] = list(self.outputs)
        return control.ss(self.A, self.B, self.C, self.D, **kw)

    def signal_arrays(self) -> dict:
        """``A, B, C, D`` and, when known, the signal names as string arrays ``inputs``, ``outputs``
        (what the pipeline's controller ``.npz`` files hold)."""
        arr = {"A": self.A, "B": self.B, "C": self.C, "D": self.D}
        if self.inputs:
            arr["inputs"] = np.asarray(self.inputs, dtype=str)
        if self.outputs:
            arr["outputs"] = np.asarray(self.outputs, dtype=str)
        return arr

    def to_arrays(self) -> dict:
        return {**self.signal_arrays(), "summary_json": _json_array(self.summary)}

    @classmethod
    def from_arrays(cls, arr):
        A, B, C, D = _mats(arr)
        s = _json_of(arr)
        for k in cls.REQUIRED:
            if k not in s:
                raise KeyError(k)
        names = {}
        for key, n in (("inputs", B.shape[1]), ("outputs", C.shape[0])):
            if key in arr:
                v = tuple(str(x) for x in np.atleast_1d(arr[key]))
                if len(v) != n:
                    raise ValueError(f"{len(v)} {key} names for {n} controller {key}")
                names[key] = v
        return cls(A, B, C, D, s, **names)


@dataclass(frozen=True, eq=False)
class Synthesis(_ControllerRecord):
    """The full-order H-infinity controller ``u = K y`` and what the report states about it.

    Attributes
    ----------
    A, B, C, D : ndarray
        Controller matrices.
    summary : dict
        JSON-able record (``gamma``, ``closed_loop_hinf``, check-speed poles, statuses, ...).
    result : HinfResult or None
        The solver result when computed in this process (None when read back).
    """

    REQUIRED = ("gamma", "closed_loop_hinf", "controller_order", "closed_loop_max_real_pole_pade",
                "stable_at_speeds_m_s")

    @property
    def gamma(self) -> float:
        """Certified bound of the delivered controller, ``gamma_b = (1 + backoff) gamma_opt`` for the LMI."""
        return float(self.summary["gamma"])

    @property
    def gamma_opt(self) -> float:
        """The optimum the synthesis reports (``gamma_opt``; the bound ``gamma`` when none is stated):
        the reference of the tuning's requirement (c)."""
        g = self.summary.get("gamma_opt")
        return float(self.gamma if g is None else g)


def check_speed_poles(gen: Callable, K, speeds, *, nmeas: int, ncon: int) -> dict:
    """``{f"{V:g}": max Re(pole)}`` of the Pade closed loop ``F_l(P(V), K)`` at each speed [1/s]."""
    from ..reduction import lower_lft

    out = {}
    for V in speeds:
        cl = lower_lft(gen(V).sys, K, nmeas=nmeas, ncon=ncon)
        out[f"{V:g}"] = float(np.max(np.linalg.eigvals(cl.A).real))
    return out


def _central_at_lmi_level(gp, res):
    """The LMI result ``res`` with the central controller at its level ``gamma_b`` delivered instead of
    its own reconstruction, and a record of both; ``res`` itself (and the reason) if the plant is not
    regular or the central controller fails its certificate."""
    import logging
    from dataclasses import replace

    from ..errors import CertificateError, MissingDependencyError, SolverError
    from ..synthesis.riccati import central_controller

    own = {"source": res.source, "order": int(res.order), "closed_loop_hinf": float(res.closed_loop_hinf)}
    try:
        cen = central_controller(gp.sys, gp.nmeas, gp.ncon, float(res.gamma), gamma_opt=float(res.gamma_opt))
    except (InputError, SolverError, CertificateError, MissingDependencyError) as exc:
        logging.getLogger(__name__).warning("central controller at the LMI level not used (%s); delivering the "
                                            "LMI's own reconstruction", exc)
        return res, {**own, "delivered": True, "central_refused": str(exc)}
    out = replace(res, controller=cen.controller, closed_loop_hinf=cen.closed_loop_hinf,
                  closed_loop_poles=cen.closed_loop_poles, order=cen.order, source="central",
                  gamma_upper=min(res.gamma_upper, cen.closed_loop_hinf),
                  gamma_opt=min(res.gamma_opt, cen.closed_loop_hinf),
                  message=f"{res.message}; delivered: {cen.message}")
    return out, {**own, "delivered": False}


def synthesis_stage(gp, gen: Callable, design) -> Synthesis:
    """H-infinity synthesis on the generalized plant ``gp`` at V_d (``design.synthesis``: LMI or
    Riccati), the closed-loop poles at the check speeds (``gen(V)``: the plant at speed V) and,
    for the LMI, the Riccati optimum as a cross-check. With the LMI and ``design.lmi_controller =
    "central"`` the delivered controller is the central one at the LMI's level ``gamma_b``
    (:func:`asedesign.synthesis.central_controller`); the LMI's own is recorded beside it."""
    import logging

    import control

    from ..synthesis.lmi import hinf_lmi
    from ..synthesis.riccati import hinf_riccati

    own = None
    if design.synthesis == "lmi":
        res = hinf_lmi(gp.sys, gp.nmeas, gp.ncon, backoff=design.lmi_backoff)  # raises if the certificate fails
        if design.lmi_controller == "central":
            res, own = _central_at_lmi_level(gp, res)
    else:
        res = hinf_riccati(gp.sys, gp.nmeas, gp.ncon)
    K = res.controller
    stab = check_speed_poles(gen, K, sorted(set(design.check_speeds) | {design.speed}), nmeas=gp.nmeas, ncon=gp.ncon)
    g_ric = None
    if design.synthesis == "lmi":
        try:  # Riccati cross-check of the LMI optimum (needs regular D12/D21, which our weights give)
            _, _, g_ric, _ = control.hinfsyn(gp.sys, gp.nmeas, gp.ncon)
            g_ric = float(g_ric)
        except Exception as exc:  # noqa: BLE001 - report, don't fail: the LMI result stands
            logging.getLogger(__name__).info("hinfsyn cross-check failed: %s", exc)
    summary = {**res.to_dict(), "method": design.synthesis, "design_speed_m_s": design.speed,
               "design_delay_s": design.delay, "generalized_plant_states": gp.sys.nstates, "gamma_riccati": g_ric,
               "closed_loop_max_real_pole_pade": stab,
               "stable_at_speeds_m_s": [float(v) for v, a in stab.items() if a < 0]}
    if own is not None:
        summary["lmi_reconstruction"] = own
    return Synthesis(*(np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D)), summary, res)


def _close(a: float, b: float, rtol: float) -> bool:
    return bool(np.isfinite(a) and np.isfinite(b) and abs(a - b) <= rtol * max(abs(a), abs(b), 1e-12))


def certify_synthesis(syn: Synthesis, gp, gen: Callable, design, *, rtol: float = 1e-5) -> str:
    """Re-certify a (cached) synthesis on the plant rebuilt from the RFA: the controller's shape,
    closed-loop stability at V_d, ``||T_zw||_inf`` by the Hamiltonian method (equal to the stated
    value to ``rtol`` and ``<= (1 + 1e-3) gamma``) and the poles at the check speeds. Returns ''
    if everything the summary states holds, else the first discrepancy."""
    from ..lti import hinf_norm
    from ..reduction import lower_lft

    S = syn.summary
    if syn.B.shape[1] != gp.nmeas or syn.C.shape[0] != gp.ncon or syn.order != S["controller_order"]:
        return f"controller of shape {syn.A.shape, syn.B.shape, syn.C.shape} does not fit the plant"
    K = syn.controller
    cl = lower_lft(gp.sys, K, nmeas=gp.nmeas, ncon=gp.ncon)
    maxre = float(np.max(np.linalg.eigvals(cl.A).real))
    if not maxre < 0:
        return f"closed loop unstable at V_d (max Re(pole) = {maxre:+.4g} 1/s)"
    h = float(hinf_norm(cl).value)
    if not _close(h, float(S["closed_loop_hinf"]), rtol):
        return f"closed-loop H-inf {h:.6g} differs from the stated {S['closed_loop_hinf']}"
    if not h <= float(S["gamma"]) * (1 + 1e-3):
        return f"closed-loop H-inf {h:.6g} exceeds the stated gamma {S['gamma']}"
    stab = check_speed_poles(gen, K, sorted(set(design.check_speeds) | {design.speed}), nmeas=gp.nmeas, ncon=gp.ncon)
    stated = S["closed_loop_max_real_pole_pade"]
    for V, a in stab.items():
        b = stated.get(V) if isinstance(stated, dict) else None
        if b is None or (a < 0) != (float(b) < 0) or abs(a - float(b)) > 1e-6 * max(1.0, abs(a)):
            return f"max Re(pole) at {V} m/s is {a:.6g}, the summary states {b}"
    if list(map(float, S["stable_at_speeds_m_s"])) != [float(v) for v, a in stab.items() if a < 0]:
        return "the stated stable speeds do not match the closed-loop poles"
    return ""


# ---------------------------------------------------------------------------------------------
# 7. reduction
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Reduction(_ControllerRecord):
    """The reduced controller (closed-loop-aware balanced truncation) and its record.

    Attributes
    ----------
    A, B, C, D : ndarray
    summary : dict
    result : ControllerReduction or None
    """

    REQUIRED = ("order", "closed_loop_stable", "hinf_reduced", "hsv")


def reduction_stage(K, gp, design, hinf_full: float) -> Reduction:
    """Reduce the full controller ``K`` to ``design.controller_order`` states (frequency-weighted,
    Enns, balanced truncation), next to plain truncation and the lowest stabilising orders."""
    from ..reduction import controller_order_scan, reduce_controller

    # closed-loop-aware (frequency-weighted, Enns) balanced truncation: plain truncation of this
    # controller to 5 states does not keep the loop stable (reported below)
    red = reduce_controller(K, gp.sys, design.controller_order, nmeas=gp.nmeas, ncon=gp.ncon,
                            weighted=True, hinf_full=hinf_full)
    plain = reduce_controller(K, gp.sys, design.controller_order, nmeas=gp.nmeas, ncon=gp.ncon,
                              hinf_full=hinf_full)
    orders = range(1, min(K.nstates - 1, 12) + 1)
    lowest = {}
    for label, kw in (("weighted", {"weighted": True}), ("plain", {})):
        scan = controller_order_scan(K, gp.sys, nmeas=gp.nmeas, ncon=gp.ncon, orders=orders, **kw)
        ok = [r.order for r in scan if r.closed_loop_stable]
        lowest[label] = min(ok) if ok else None
    stable_orders = [lowest["weighted"]] if lowest["weighted"] else []
    Kr = red.controller
    summary = {
        "order": red.order, "method": "frequency-weighted (closed-loop) balanced truncation",
        "plain_bt_closed_loop_stable": bool(plain.closed_loop_stable),
        "plain_bt_max_real_pole": float(plain.max_real_pole),
        "lowest_stabilising_order_plain_bt": lowest["plain"],
        "hsv": red.reduction.hsv.tolist(), "closed_loop_stable": bool(red.closed_loop_stable),
        "hinf_full": red.hinf_full, "hinf_reduced": red.hinf_reduced, "hinf_growth": red.hinf_growth,
        "controller_error_hinf": red.controller_error,
        "lowest_stabilising_order": min(stable_orders) if stable_orders else None,
    }
    return Reduction(*(np.asarray(m, dtype=float) for m in (Kr.A, Kr.B, Kr.C, Kr.D)), summary, red)


def certify_reduction(red: Reduction, gp, *, rtol: float = 1e-5) -> str:
    """Re-certify a (cached) reduced controller: order, closed-loop stability at V_d as stated and,
    if stable, ``||T_zw||_inf`` equal to the stated value. '' if it holds, else the discrepancy."""
    from ..lti import hinf_norm
    from ..reduction import lower_lft

    S = red.summary
    if red.A.shape[0] != S["order"] or red.B.shape[1] != gp.nmeas or red.C.shape[0] != gp.ncon:
        return "reduced controller shape does not fit the plant or the stated order"
    cl = lower_lft(gp.sys, red.controller, nmeas=gp.nmeas, ncon=gp.ncon)
    maxre = float(np.max(np.linalg.eigvals(cl.A).real))
    if (maxre < 0) != bool(S["closed_loop_stable"]):
        return f"closed loop max Re(pole) {maxre:+.4g} 1/s, the summary states stable = {S['closed_loop_stable']}"
    if maxre < 0 and not _close(float(hinf_norm(cl).value), float(S["hinf_reduced"]), rtol):
        return f"closed-loop H-inf differs from the stated {S['hinf_reduced']}"
    return ""


# ---------------------------------------------------------------------------------------------
# 8. delay margins
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SimCurve:
    """A closed-loop time history: time [s] and the first modal coordinate q_1."""

    t: np.ndarray
    q1: np.ndarray


@dataclass(frozen=True, eq=False)
class DelayStudy(_NpzIO):
    """Critical delays of the reduced (and full) controller, simulations and root panels.

    Attributes
    ----------
    summary : dict
        ``critical_delay_s``, ``critical_delay_full_order_s``, ``verified``, ``simulations_at_<V>_m_s``.
    panels : tuple of (str, ndarray)
        Rightmost roots at each speed's critical delay (fig. 13).
    simulations : dict
        ``label -> SimCurve`` (fig. 15).
    """

    summary: dict
    panels: tuple
    simulations: dict

    def critical_delays(self, speeds) -> dict:
        """``{V: tau_c}`` [s] at ``speeds`` [m/s]."""
        return {V: float(self.summary["critical_delay_s"][f"{V:g}"]) for V in speeds}

    def to_arrays(self) -> dict:
        arr = {"summary_json": _json_array(self.summary),
               "panel_titles": np.asarray(json.dumps([t for t, _ in self.panels]))}
        arr.update({f"panel_{i}": r for i, (_, r) in enumerate(self.panels)})
        for label, c in self.simulations.items():
            arr[f"sim_t_{label}"], arr[f"sim_q1_{label}"] = c.t, c.q1
        return arr

    @classmethod
    def from_arrays(cls, arr, *, first_speed: float) -> "DelayStudy":
        s = _json_of(arr)
        sims = s[f"simulations_at_{first_speed:g}_m_s"]
        titles = json.loads(str(arr["panel_titles"]))
        panels = tuple((str(t), np.asarray(arr[f"panel_{i}"])) for i, t in enumerate(titles))
        curves = {lab: SimCurve(np.asarray(arr[f"sim_t_{lab}"]), np.asarray(arr[f"sim_q1_{lab}"])) for lab in sims}
        if not isinstance(s.get("critical_delay_s"), dict):
            raise KeyError("critical_delay_s")
        return cls(s, panels, curves)


#: The time histories of the delay stage (fig. 15): ``(label, tau / tau_c, t_end [s])``.
SIMULATIONS = (("0.5tc", 0.5, 20.0), ("0.9tc", 0.9, 20.0), ("1.2tc", 1.2, 40.0))

#: Initial modal displacement of mode 1 of those simulations [kg^1/2 m]; the controller is switched on at T_CTRL [s].
SIM_Q0, T_CTRL = 1e-2, 0.5


def delay_simulations(system, actuators, K, V: float, tc: float, rho: float):
    """``(loop, {label: (tau [s], Simulation)})``: the exact-delay loop of ``K`` at ``V`` [m/s]
    simulated at each :data:`SIMULATIONS` delay ``factor x tc`` [s], from ``q_1 = SIM_Q0``, the
    controller switched on at :data:`T_CTRL` (full state kept: ``sim.x``, ``loop.state_names``)."""
    from ..delay import simulate_closed_loop
    from ..wing.delay import wing_delayed_loop

    loop = wing_delayed_loop(system, actuators, K, V, rho)
    x0 = np.zeros(loop.n_plant)
    x0[0] = SIM_Q0
    out = {}
    for label, factor, t_end in SIMULATIONS:
        tau = factor * tc
        out[label] = (tau, simulate_closed_loop(loop, tau, t_end, x0=x0, t_ctrl=T_CTRL, dt=min(tau / 8, 2e-3)))
    return loop, out


def delay_stage(system, actuators, K_full, K_reduced, design, rho: float) -> DelayStudy:
    """Critical delays (crossing method) of the reduced and the full controller at
    ``design.delay_speeds``; at the first speed three simulations at 0.5, 0.9, 1.2 tau_c (fig. 15);
    the rightmost roots at each speed's critical delay (fig. 13)."""
    from ..delay import envelope_growth_rate, rightmost_roots
    from ..wing.delay import wing_critical_delays, wing_delayed_loop

    V0 = design.delay_speeds[0]
    study = wing_critical_delays(system, actuators, K_reduced, design.delay_speeds, rho)
    full = wing_critical_delays(system, actuators, K_full, design.delay_speeds, rho)
    tc = study.critical_delay_s
    S = {"critical_delay_s": {f"{V:g}": t for V, t in tc.items()},
         "critical_delay_full_order_s": {f"{V:g}": t for V, t in full.critical_delay_s.items()},
         "verified": [r.verified for r in study.results]}
    tc0 = tc[V0]
    sims, curves = {}, {}
    if np.isfinite(tc0) and tc0 > 0:
        loop, runs = delay_simulations(system, actuators, K_reduced, V0, tc0, rho)
        for (label, _, t_end), (tau, sim) in zip(SIMULATIONS, runs.values()):
            lam = rightmost_roots(loop.matrices(), [0.0, tau], count=4).spectral_abscissa
            g = envelope_growth_rate(sim.t, sim.x[:, 0], t_start=0.5 * t_end)
            sims[label] = {"tau_s": tau, "spectral_abscissa": float(lam), "envelope_rate": float(g.rate),
                           "decays": bool(g.rate < 0)}
            curves[label] = SimCurve(np.asarray(sim.t), np.asarray(sim.x[:, 0]))
    S["simulations_at_%g_m_s" % V0] = sims
    panels = []  # rightmost roots at each speed's critical delay (fig. 13)
    for V in design.delay_speeds:
        t_v = tc[V]
        if not (np.isfinite(t_v) and t_v > 0):
            continue
        lp = wing_delayed_loop(system, actuators, K_reduced, V, rho)
        rr = rightmost_roots(lp.matrices(), [0.0, t_v], count=12)
        panels.append((f"V = {V:g} m/s, tau = tau_c = {t_v:.4g} s", rr.roots))
    return DelayStudy(S, tuple(panels), curves)


# ---------------------------------------------------------------------------------------------
# 9. fixed-order tuning with exact delays
# ---------------------------------------------------------------------------------------------
_TUNE_METHODS = {"epigraph": "epigraph SQP on the local peaks (trust region), cutting planes"}


@dataclass(frozen=True, eq=False)
class Tuning(_ControllerRecord):
    """The tuned fixed-order controller and its record (stage 9).

    Attributes
    ----------
    A, B, C, D : ndarray
    summary : dict
        Status, requirements (a)-(c), critical delays, abscissae at tau_d, H-inf values.
    """

    REQUIRED = ("order", "abscissa_at_tau_d", "requirements", "critical_delay_s", "hinf", "status")

    @property
    def note(self) -> str:
        """One line for the progress display."""
        T = self.summary
        req = T["requirements"]
        return (f"{T['status']}, H-inf {T['hinf'][0]:.4g} (bound {req['c_bound']:.4g}), "
                f"(a) {req['a_stable_at_tau_d']}, (b) {req['b_critical_delay']}")


def tuning_speeds(design) -> list:
    """Speeds of the tuning and its verification [m/s]: the check speeds refined to a 0.5 m/s grid
    between their extremes ((a) holds between samples), the tuning speeds and V_d."""
    cs = design.tune_check_speeds
    fine = np.round(np.arange(min(cs), max(cs) + 1e-9, 0.5), 6)
    return sorted(set(map(float, fine)) | set(cs) | set(design.tune_speeds) | {design.speed})


def tuning_stage(system, actuators, gen_plain: Callable, K_full, K_reduced, critical_delays: Mapping, gamma: float,
                 design, rho: float, *, extra_plants: Sequence = ()) -> Tuning:
    """Fixed-order tuning of ``K_reduced`` with exact-delay root constraints (issue 10).

    Requirements (a) stability at ``tau_d`` at every ``tune_check_speeds``, (b) critical delay
    ``>= tune_margin_factor x`` that of the reduced controller at ``tune_speeds``, (c) exact-delay
    H-infinity at ``V_d`` (minimised; compared with ``tune_hinf_factor x gamma``), each verified
    afterwards on the delay module's own loop (``wing_delayed_loop``, no generalized plant).
    ``gen_plain(V)`` is the delay-free generalized plant at speed V. ``extra_plants`` (DelayedPlant,
    e.g. sampled wings at ``V_d``: robust tuning, issue 18) are passed to
    :func:`asedesign.wing.tuning.tune_wing` as more performance scenarios at ``tau_d``; the summary
    then records their abscissae and peaks at the tuned controller (``"extra_plants"``).
    """
    import control

    from ..tuning.delayed import delayed_hinf
    from ..tuning.fixed_order import DelayedPlant, closed_loop
    from ..wing.tuning import WingTuningOptions, tune_wing, verify_wing_controller

    tau_d, tc, Kr, K = float(design.tune_delays[0]), critical_delays, K_reduced, K_full

    def dplant(V):
        g = gen_plain(V)
        return DelayedPlant.from_statespace(g.sys, control_inputs=list(g.controls), measured_outputs=list(g.measurements),
                                            disturbance_inputs=list(g.disturbances),
                                            performance_outputs=list(g.errors), name=f"V={V:g}")

    speeds = tuning_speeds(design)
    plants = {float(V): dplant(V) for V in speeds}
    req = {float(V): design.tune_margin_factor * float(tc[V]) for V in design.tune_speeds
           if V in tc and np.isfinite(tc[V]) and tc[V] > 0}
    w = tune_wing(plants, (np.asarray(Kr.A), np.asarray(Kr.B), np.asarray(Kr.C)), design_speed=design.speed,
                  tau_d=tau_d, required=req, extra_plants=tuple(extra_plants),
                  options=WingTuningOptions(delta=design.tune_margin, max_rounds=design.tune_rounds,
                                            max_iter=design.tune_epigraph_iter, time_limit=design.tune_time_limit or None))
    res = w.result
    Ac, Bc, Cc, Dc = w.controller
    Kt = control.ss(Ac, Bc, Cc, Dc)
    # independent verification on the delay module's loop (eq. 47 from the aeroelastic system)
    ver = verify_wing_controller(system, actuators, Kt, rho=rho, tau_d=tau_d, speeds=speeds,
                                 margin_speeds=sorted(set(design.delay_speeds) | set(req)))
    tca = ver.critical_delay_s
    h_full = float(delayed_hinf(closed_loop(plants[float(design.speed)], K.A, K.B, K.C, K.D, tau_d), n_grid=3000).value)
    h_t = float(w.check.hinf)
    summary = {
        "order": int(np.asarray(Ac).shape[0]), "method": _TUNE_METHODS[design.tune_method],
        "margin_model": design.tune_margin_model,
        "status": res.info.status.value, "raw_status": res.info.raw_status, "message": res.info.message,
        "iterations": res.info.iterations, "feasible": bool(res.feasible),
        "verification_passed": bool(res.verification.passed),
        "rounds": list(w.rounds), "scenarios": list(w.scenarios),
        "abscissa": dict(zip(w.scenarios, map(float, res.abscissa))),
        "hinf": [h_t],
        "hinf_start": float(w.start_check.hinf),
        "hinf_full_order_exact_delay": h_full, "gamma_full": gamma,
        "critical_delay_s": {f"{V:g}": tca[float(V)] for V in design.delay_speeds},
        "critical_delay_before_s": {f"{V:g}": t for V, t in tc.items()},
        "required_critical_delay_s": {f"{V:g}": t for V, t in req.items()},
        "abscissa_at_tau_d": {f"{V:g}": a for V, a in ver.abscissa_tau_d.items()},
        "requirements": {
            "a_stable_at_tau_d": ver.stable,
            "b_critical_delay": ver.margins_ok(req),
            "c_hinf_within_factor": bool(h_t <= design.tune_hinf_factor * gamma),
            "c_bound": design.tune_hinf_factor * gamma,
        },
        "solve_s": w.solve_s,
    }
    if extra_plants:
        summary["extra_plants"] = {"n": len(extra_plants), "names": [str(P.name) for P in extra_plants],
                                   "abscissa_tau_d": [float(a) for a in w.check.abscissa_extra],
                                   "hinf": [float(h) for h in w.check.hinf_extra]}
    return Tuning(*(np.asarray(m, dtype=float) for m in (Ac, Bc, Cc, Dc)), summary)


def certify_tuning(tun: Tuning, system, actuators, design, rho: float, *, atol: float = 1e-6) -> str:
    """Re-certify a (cached) tuned controller: its order, and at V_d and every check speed the
    spectral abscissa of the delayed loop at tau_d (rightmost roots of eq. 47, rebuilt from the
    aeroelastic system) equal to the stated one to ``atol`` [1/s], with the same sign, and
    requirement (a) as stated. '' if it holds, else the first discrepancy."""
    from ..delay import rightmost_roots
    from ..wing.delay import wing_delayed_loop

    S = tun.summary
    if tun.A.shape[0] != S["order"]:
        return f"tuned controller has {tun.A.shape[0]} states, the summary states {S['order']}"
    tau_d, K = float(design.tune_delays[0]), tun.controller
    stated = S["abscissa_at_tau_d"]
    all_neg = True
    for V in sorted(set(map(float, design.tune_check_speeds)) | {float(design.speed)}):
        b = stated.get(f"{V:g}")
        loop = wing_delayed_loop(system, actuators, K, V, rho)
        a = float(rightmost_roots(loop.matrices(), [0.0, tau_d], count=4).spectral_abscissa)
        all_neg &= a < 0
        if b is None or (a < 0) != (float(b) < 0) or abs(a - float(b)) > atol:
            return f"spectral abscissa at {V:g} m/s, tau_d is {a:.6g} 1/s, the summary states {b}"
    if S["requirements"]["a_stable_at_tau_d"] and not all_neg:
        return "requirement (a) is stated met but a check speed is unstable"
    return ""

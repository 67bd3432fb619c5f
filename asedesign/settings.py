"""Validated later sections of a problem file: ``[actuators]``, ``[weights]``, ``[design]``.

``asedesign.problem`` keeps these sections as read-only raw mappings; the functions here turn
them into frozen dataclasses with the same error style (dotted key, value, rule). Every key has a
default equal to the seed paper's choice (or ours, where the paper is silent: docs/decisions.md).

``[actuators]`` (eqs. 37-38, G.1)::

    a1 = 420.0        # [1/s]
    a2 = 1.68e5       # [1/s^2]
    a3 = 3.2e6        # [1/s^3]
    abar3 = 3.2e6     # [1/s^3]  numerator
    mixing = [1.0, 1.0, 1.0, 1.0]   # k_LEI, k_TEI, k_LEO, k_TEO (eq. 38)

``[weights]`` -- transfer functions in s [rad/s] as coefficient lists, highest power first::

    act_num = [...]   act_den = [...]     # W_act on each of the two commands
    noise_num = [...] noise_den = [...]   # W_noise on each accelerometer [m/s^2]
    per_num = [...]   per_den = [...]     # W_per shape (low-pass) on each performance signal
    per_scale = [10.0, 10.0]              # W_per gains: 1 / (allowed h [m], allowed alpha [rad])
    dist_gain = 0.1                       # size of the command disturbance input [rad]

``[design]``::

    speed = 23.0            # V_d [m/s] (Table 1)
    delay = 0.014           # tau_d [s] (Table 1)
    pade_order = 2          # eq. (41)
    rfa_lags = 6            # section 7.2
    rfa_a2 = true
    controller_order = 5    # Appendix H
    check_speeds = [10.0, 19.0, 21.0, 23.0]   # [m/s] closed-loop checks (V > 0)
    delay_speeds = [20.0, 21.0, 22.0, 23.0]   # [m/s] critical delays (fig. 13)
    tune_speeds = [20.0, 21.0, 22.0, 23.0]    # [m/s] tuning scenarios
    tune_delays = [0.014]                     # [s]
    tune_margin = 0.02                         # delta in Re(lambda) <= -delta at tau_d and tau = 0 [1/s]
    synthesis = "riccati"   # "riccati" (control.hinfsyn, default: seconds) or "lmi" (cvxpy + Clarabel: minutes
                            # on the 38-state wing plant, see docs/synthesis.md); both certified alike
    tune = true             # run the fixed-order delay-aware tuning stage
    tune_max_iter = 60      # BFGS iterations per phase of the tuning (penalty, each barrier weight)
    tune_check_speeds = [0.5, 1, 2, 5, 10, 15, 18, 19, 20, 21, 22, 23, 24, 25]  # [m/s] stability at tau_d required
    tune_margin_factor = 1.5   # required critical delay at tune_speeds: factor x that of the reduced controller
    tune_hinf_factor = 1.2     # (c): exact-delay H-inf at V_d within this factor of the full-order gamma (reported)
    tune_rounds = 3            # cutting-plane rounds (violated check scenarios added)
    tune_time_limit = 0        # [s] optional wall-time cap of the tuning optimiser; 0 = none (the default:
                               # the iteration budget alone decides, so results do not depend on machine load)
    tune_method = "epigraph"   # "epigraph" (SQP on the local peaks alone, the default: ~55 s on the seed wing),
                               # "barrier" (penalty + log-barrier BFGS) or "barrier+epigraph" (barrier, then
                               # the SQP)
    tune_epigraph_iter = 300   # outer iterations of the epigraph SQP per cutting-plane round
    tune_margin_model = "interval"  # how the SQP sees (b): "interval" (max over tau <= tau_req of Re lambda,
                               # one smooth row per local maximum over the delay) or "critical_delay"
                               # (tau_c >= tau_req; tau_c jumps where a root branch grazes the axis)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .plant.actuators import ActuatorSystem, Servo, actuator_system
from .problem import Problem, _integer, _keys, _number, _positive

__all__ = ["ActuatorSettings", "WeightSettings", "DesignSettings", "actuator_settings", "weight_settings",
           "design_settings"]


def _time_limit(value) -> float:
    """``design.tune_time_limit``: a wall-time cap [s] > 0, or 0 for none."""
    v = _number("design.tune_time_limit", value)
    if not (np.isfinite(v) and v >= 0):
        raise InputError("design.tune_time_limit", value, "must be a finite time >= 0 [s] (0 = no limit)")
    return float(v)


def _list(key: str, value, *, length: int | None = None, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise InputError(key, value, "must be a list of numbers")
    if length is not None and len(value) != length:
        raise InputError(key, value, f"must hold {length} numbers")
    if len(value) == 0:
        raise InputError(key, value, "must not be empty")
    f = _positive if positive else _number
    return tuple(f(f"{key}[{i}]", v) for i, v in enumerate(value))


def _poly(key: str, value) -> tuple[float, ...]:
    c = _list(key, value)
    if c[0] == 0.0:
        raise InputError(key, value, "leading coefficient must be non-zero")
    return c


@dataclass(frozen=True)
class ActuatorSettings:
    """Servo data and the mixing of eq. (38)."""

    servo: Servo
    mixing: tuple[float, float, float, float]

    def system(self) -> ActuatorSystem:
        return actuator_system(self.servo, np.array(self.mixing))


def actuator_settings(problem: Problem) -> ActuatorSettings:
    """Parse ``[actuators]`` (defaults: eq. G.1 and unit mixing)."""
    raw = dict(problem.actuators)
    _keys("actuators", raw, (), ("a1", "a2", "a3", "abar3", "mixing"))
    vals = {k: _positive(f"actuators.{k}", raw.get(k, d)) for k, d in
            (("a1", 420.0), ("a2", 1.68e5), ("a3", 3.2e6), ("abar3", 3.2e6))}
    mixing = _list("actuators.mixing", raw.get("mixing", [1.0, 1.0, 1.0, 1.0]), length=4)
    if mixing[0] == mixing[1] == 0.0 or mixing[2] == mixing[3] == 0.0:
        raise InputError("actuators.mixing", mixing, "each command must drive at least one surface")
    try:
        servo = Servo(**vals)
    except InputError as exc:
        raise InputError("actuators", vals, exc.rule) from None
    return ActuatorSettings(servo=servo, mixing=mixing)


@dataclass(frozen=True)
class WeightSettings:
    """Weights of the H-infinity interconnection (section 5, fig. 4) as polynomial coefficients."""

    act: tuple[tuple[float, ...], tuple[float, ...]]
    noise: tuple[tuple[float, ...], tuple[float, ...]]
    per: tuple[tuple[float, ...], tuple[float, ...]]
    per_scale: tuple[float, ...]
    dist_gain: float

    def transfer_functions(self):
        """``(W_act, W_noise, W_per_shape)`` as ``control.TransferFunction`` (SISO)."""
        import control

        return tuple(control.tf(list(n), list(d)) for n, d in (self.act, self.noise, self.per))


#: Our default weights (the paper gives none): docs/decisions.md.
DEFAULT_WEIGHTS = {
    # W_act: 0.5 at low frequency rising to 50 above ~1000 rad/s (actuator bandwidth 400 rad/s)
    "act_num": [0.5 / 10.0, 0.5],
    "act_den": [1.0 / 1000.0, 1.0],
    # W_noise: 0.01 m/s^2 sensor noise, flat
    "noise_num": [0.01],
    "noise_den": [1.0],
    # W_per: first-order low-pass, corner 20 rad/s (below the flutter frequency ~31 rad/s)
    "per_num": [1.0],
    "per_den": [1.0 / 20.0, 1.0],
    "per_scale": [10.0, 10.0],  # 0.1 m deflection, 0.1 rad twist
    "dist_gain": 0.1,  # command disturbance of 0.1 rad
}


def weight_settings(problem: Problem) -> WeightSettings:
    """Parse ``[weights]`` (defaults: :data:`DEFAULT_WEIGHTS`)."""
    raw = dict(problem.weights)
    _keys("weights", raw, (), tuple(DEFAULT_WEIGHTS))
    g = {k: raw.get(k, v) for k, v in DEFAULT_WEIGHTS.items()}
    out = {}
    for w in ("act", "noise", "per"):
        num = _poly(f"weights.{w}_num", g[f"{w}_num"])
        den = _poly(f"weights.{w}_den", g[f"{w}_den"])
        if len(num) > len(den):
            raise InputError(f"weights.{w}_num", num, "weight must be proper (numerator degree <= denominator degree)")
        roots = np.roots(den) if len(den) > 1 else np.array([])
        if np.any(roots.real >= 0):
            raise InputError(f"weights.{w}_den", den, "weight must be stable (all poles in the left half-plane)")
        out[w] = (num, den)
    n_per = 2 if problem.sensors is not None else 0
    per_scale = _list("weights.per_scale", g["per_scale"], length=n_per or None, positive=True)
    dist = _number("weights.dist_gain", g["dist_gain"])
    if dist < 0:
        raise InputError("weights.dist_gain", dist, "must be >= 0")
    return WeightSettings(act=out["act"], noise=out["noise"], per=out["per"], per_scale=per_scale, dist_gain=dist)


@dataclass(frozen=True)
class DesignSettings:
    """Design point and study settings (Table 1, section 7)."""

    speed: float
    delay: float
    pade_order: int
    rfa_lags: int
    rfa_a2: bool
    controller_order: int
    check_speeds: tuple[float, ...]
    delay_speeds: tuple[float, ...]
    tune_speeds: tuple[float, ...]
    tune_delays: tuple[float, ...]
    tune_margin: float
    synthesis: str = "riccati"
    tune: bool = True
    tune_max_iter: int = 60
    tune_check_speeds: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0)
    tune_margin_factor: float = 1.5
    tune_hinf_factor: float = 1.2
    tune_rounds: int = 3
    tune_time_limit: float = 0.0
    tune_method: str = "epigraph"
    tune_epigraph_iter: int = 300
    tune_margin_model: str = "interval"


_DESIGN_DEFAULTS = {
    "speed": 23.0,
    "delay": 0.014,
    "pade_order": 2,
    "rfa_lags": 6,
    "rfa_a2": True,
    "controller_order": 5,
    "check_speeds": [10.0, 19.0, 21.0, 23.0],
    "delay_speeds": [20.0, 21.0, 22.0, 23.0],
    "tune_speeds": [20.0, 21.0, 22.0, 23.0],
    "tune_delays": [0.014],
    "tune_margin": 0.02,
    "synthesis": "riccati",
    "tune": True,
    "tune_max_iter": 60,
    "tune_check_speeds": [0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0],
    "tune_margin_factor": 1.5,
    "tune_hinf_factor": 1.2,
    "tune_rounds": 3,
    "tune_time_limit": 0.0,
    "tune_method": "epigraph",
    "tune_epigraph_iter": 300,
    "tune_margin_model": "interval",
}


def design_settings(problem: Problem) -> DesignSettings:
    """Parse ``[design]`` (defaults: Table 1 of the paper and section 7)."""
    raw = dict(problem.design)
    _keys("design", raw, (), tuple(_DESIGN_DEFAULTS))
    g = {k: raw.get(k, v) for k, v in _DESIGN_DEFAULTS.items()}
    delay = _number("design.delay", g["delay"])
    if delay < 0:
        raise InputError("design.delay", delay, "must be >= 0 [s]")
    if not isinstance(g["rfa_a2"], bool):
        raise InputError("design.rfa_a2", g["rfa_a2"], "must be true or false")
    order = _integer("design.pade_order", g["pade_order"], minimum=0)
    tune_delays = _list("design.tune_delays", g["tune_delays"])
    if any(t < 0 for t in tune_delays):
        raise InputError("design.tune_delays", tune_delays, "delays must be >= 0 [s]")
    margin = _number("design.tune_margin", g["tune_margin"])
    if margin < 0:
        raise InputError("design.tune_margin", margin, "must be >= 0 [1/s]")
    if g["synthesis"] not in ("lmi", "riccati"):
        raise InputError("design.synthesis", g["synthesis"], 'must be "lmi" (cvxpy/Clarabel) or "riccati" (control.hinfsyn)')
    if g["tune_margin_model"] not in ("interval", "critical_delay"):
        raise InputError("design.tune_margin_model", g["tune_margin_model"], 'must be "interval" or "critical_delay"')
    if g["tune_method"] not in ("barrier", "barrier+epigraph", "epigraph"):
        raise InputError("design.tune_method", g["tune_method"], 'must be "barrier", "barrier+epigraph" or "epigraph"')
    if not isinstance(g["tune"], bool):
        raise InputError("design.tune", g["tune"], "must be true or false")
    return DesignSettings(
        synthesis=g["synthesis"],
        tune=g["tune"],
        tune_max_iter=_integer("design.tune_max_iter", g["tune_max_iter"], minimum=1),
        tune_check_speeds=_list("design.tune_check_speeds", g["tune_check_speeds"], positive=True),
        tune_margin_factor=_positive("design.tune_margin_factor", g["tune_margin_factor"]),
        tune_hinf_factor=_positive("design.tune_hinf_factor", g["tune_hinf_factor"]),
        tune_rounds=_integer("design.tune_rounds", g["tune_rounds"], minimum=1),
        tune_time_limit=_time_limit(g["tune_time_limit"]),
        tune_method=g["tune_method"],
        tune_epigraph_iter=_integer("design.tune_epigraph_iter", g["tune_epigraph_iter"], minimum=1),
        tune_margin_model=g["tune_margin_model"],
        speed=_positive("design.speed", g["speed"]),
        delay=delay,
        pade_order=order,
        rfa_lags=_integer("design.rfa_lags", g["rfa_lags"], minimum=1),
        rfa_a2=g["rfa_a2"],
        controller_order=_integer("design.controller_order", g["controller_order"], minimum=1),
        check_speeds=_list("design.check_speeds", g["check_speeds"], positive=True),
        delay_speeds=_list("design.delay_speeds", g["delay_speeds"], positive=True),
        tune_speeds=_list("design.tune_speeds", g["tune_speeds"], positive=True),
        tune_delays=tune_delays,
        tune_margin=margin,
    )

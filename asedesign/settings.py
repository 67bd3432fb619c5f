"""Typed configuration of a problem file's control sections: ``[actuators]``, ``[weights]``, ``[design]``.

Each section is a frozen dataclass whose fields are exactly the section's keys. **Every default is
written once, as the field's default** (the seed paper's choice, or ours where the paper is silent:
``docs/decisions.md``); each field's unit and rule live in its ``metadata`` beside it, and
``problems/README.md`` documents them (a test checks the README against these fields).

Validation runs in ``__post_init__``, so a section built from a file (:meth:`Section.from_table`,
called by :func:`asedesign.problem.parse_problem`), by hand, or changed with :meth:`Section.replace`
(what :meth:`asedesign.problem.Problem.with_overrides` and the CLI use) is checked the same way:
every refusal is an :class:`~asedesign.errors.InputError` naming the dotted key
(``design.rfa_lags``), the value and the rule.

A loaded :class:`~asedesign.problem.Problem` carries the three sections typed as
``problem.actuators``, ``problem.weights``, ``problem.design``; :func:`actuator_settings`,
:func:`weight_settings` and :func:`design_settings` return them (the names the stages call).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar

from .errors import InputError
from .validation import boolean, check_keys, choice, integer, number, numbers, table

__all__ = ["Section", "ActuatorSettings", "WeightSettings", "DesignSettings", "actuator_settings",
           "weight_settings", "design_settings", "SYNTHESIS_METHODS", "TUNE_METHODS", "TUNE_MARGIN_MODELS"]

SYNTHESIS_METHODS = ("riccati", "lmi")
LMI_CONTROLLERS = ("central", "lmi")
TUNE_METHODS = ("epigraph",)  # the barrier methods lost (docs/tuning.md, history) and were removed
TUNE_MARGIN_MODELS = ("interval",)  # the critical-delay rows lost (docs/tuning.md) and were removed


# ----------------------------------------------------------------------------------------
# field checks: (dotted key, value) -> normalised value, InputError otherwise
# ----------------------------------------------------------------------------------------
def _real(*, minimum: float | None = None, strict: bool = False) -> Callable[[str, Any], float]:
    def check(key, value):
        v = number(key, value)
        if minimum is not None and ((strict and not v > minimum) or (not strict and not v >= minimum)):
            raise InputError(key, v, f"must be {'>' if strict else '>='} {minimum:g}")
        return v
    check.rule = ("any finite number" if minimum is None else f"{'>' if strict else '>='} {minimum:g}")
    return check


def _int(minimum: int, maximum: int | None = None):
    def check(key, value):
        return integer(key, value, minimum=minimum, maximum=maximum)
    check.rule = f"integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else "")
    return check


def _bool(key, value):
    return boolean(key, value)


_bool.rule = "true or false"


def _choice(options):
    def check(key, value):
        return choice(key, value, options)
    check.rule = " or ".join(f'"{o}"' for o in options)
    return check


def _reals(*, length: int | None = None, minimum: float | None = None, strict: bool = False):
    def check(key, value):
        return numbers(key, value, length=length, minimum=minimum, strict=strict)
    rule = "non-empty list" if length is None else f"list of {length}"
    if minimum is not None:
        rule += f", each {'>' if strict else '>='} {minimum:g}"
    check.rule = rule
    return check


def _poly(key, value):
    c = numbers(key, value)
    if c[0] == 0.0:
        raise InputError(key, list(c), "leading coefficient must be non-zero")
    return c


_poly.rule = "coefficients in s, highest power first, leading one non-zero"


def _key(default, check, unit: str, doc: str):
    """A section key: its default (written here only), check, unit and meaning."""
    return field(default=default, metadata={"check": check, "unit": unit, "doc": doc})


class Section:
    """Behaviour shared by the three sections (a mixin of frozen dataclasses).

    Subclasses set ``SECTION`` (the TOML table name) and may define ``_check_together`` for
    rules that involve several keys.
    """

    SECTION: ClassVar[str] = ""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(f"{self.SECTION}.{f.name}", getattr(self, f.name)))
        self._check_together()

    def _check_together(self) -> None:
        """Rules between keys (none by default)."""

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The section's keys (= field names), in order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_table(cls, raw: Mapping[str, Any] | None = None):
        """Validate a parsed TOML table (missing keys take their defaults; unknown keys are refused)."""
        raw = table(cls.SECTION, {} if raw is None else raw)
        check_keys(cls.SECTION, raw, (), cls.keys())
        return cls(**dict(raw))

    def replace(self, **changes):
        """A copy with some keys changed, validated like the original (unknown keys refused)."""
        check_keys(self.SECTION, changes, (), self.keys())
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """``{key: value}`` of every key (tuples stay tuples)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def documentation(cls) -> list[tuple[str, str, Any, str, str]]:
        """``(key, unit, default, rule, meaning)`` of every key (what ``problems/README.md`` lists)."""
        return [(f.name, f.metadata["unit"], f.default, f.metadata["check"].rule, f.metadata["doc"])
                for f in dataclasses.fields(cls)]


# ----------------------------------------------------------------------------------------
# [actuators]
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ActuatorSettings(Section):
    """Servo ``abar3 / (s^3 + a1 s^2 + a2 s + a3)`` of eq. (37) and the mixing of eq. (38).

    Defaults: eq. (G.1) (unit DC gain) and unit mixing. Attributes are the ``[actuators]`` keys.
    """

    SECTION: ClassVar[str] = "actuators"

    a1: float = _key(420.0, _real(minimum=0.0, strict=True), "1/s", "servo denominator coefficient of s^2 (eq. 37)")
    a2: float = _key(1.68e5, _real(minimum=0.0, strict=True), "1/s^2", "servo denominator coefficient of s")
    a3: float = _key(3.2e6, _real(minimum=0.0, strict=True), "1/s^3", "servo denominator constant; a1 a2 > a3 (stable)")
    abar3: float = _key(3.2e6, _real(minimum=0.0, strict=True), "1/s^3", "servo numerator (DC gain abar3/a3)")
    mixing: tuple[float, float, float, float] = _key(
        (1.0, 1.0, 1.0, 1.0), _reals(length=4), "-",
        "k_LEI, k_TEI, k_LEO, k_TEO of eq. (38): surface deflection per command; "
        "each command must drive a surface")

    def _check_together(self) -> None:
        m = self.mixing
        if m[0] == m[1] == 0.0 or m[2] == m[3] == 0.0:
            raise InputError("actuators.mixing", list(m), "each command must drive at least one surface")
        if not self.a1 * self.a2 > self.a3:
            raise InputError("actuators.a3", self.a3,
                             f"must be < a1*a2 = {self.a1 * self.a2:g} (Routh-Hurwitz: stable servo)")

    @property
    def servo(self):
        """The :class:`asedesign.plant.actuators.Servo` of eq. (37)."""
        from .plant.actuators import Servo

        return Servo(a1=self.a1, a2=self.a2, a3=self.a3, abar3=self.abar3)

    def system(self):
        """The two-command actuator system (:func:`asedesign.plant.actuators.actuator_system`)."""
        import numpy as np

        from .plant.actuators import actuator_system

        return actuator_system(self.servo, np.array(self.mixing))


# ----------------------------------------------------------------------------------------
# [weights]
# ----------------------------------------------------------------------------------------
def _proper_stable(key: str, num: tuple[float, ...], den: tuple[float, ...]) -> None:
    import numpy as np

    if len(num) > len(den):
        raise InputError(f"{key}_num", list(num), "weight must be proper (numerator degree <= denominator degree)")
    roots = np.roots(den) if len(den) > 1 else np.array([])
    if np.any(roots.real >= 0):
        raise InputError(f"{key}_den", list(den), "weight must be stable (all poles in the left half-plane)")


@dataclass(frozen=True)
class WeightSettings(Section):
    """Weights of the H-infinity interconnection (section 5, fig. 4), polynomials in s [rad/s].

    The paper gives none; the defaults are ours (``docs/decisions.md``). Attributes are the
    ``[weights]`` keys; :attr:`act`, :attr:`noise`, :attr:`per` pair numerator and denominator.
    """

    SECTION: ClassVar[str] = "weights"

    act_num: tuple[float, ...] = _key((0.05, 0.5), _poly, "-",
                                      "W_act numerator on each command: 0.5 at low frequency ...")
    act_den: tuple[float, ...] = _key((0.001, 1.0), _poly, "-",
                                      "... rising to 50 above ~1000 rad/s (actuator bandwidth ~400 rad/s); stable")
    noise_num: tuple[float, ...] = _key((0.01,), _poly, "m/s^2", "W_noise numerator on each accelerometer (flat 0.01)")
    noise_den: tuple[float, ...] = _key((1.0,), _poly, "-", "W_noise denominator; stable")
    per_num: tuple[float, ...] = _key((1.0,), _poly, "-", "W_per shape numerator (low-pass)")
    per_den: tuple[float, ...] = _key((0.05, 1.0), _poly, "-",
                                      "W_per shape denominator: corner 20 rad/s, below the flutter frequency; stable")
    per_scale: tuple[float, ...] = _key((10.0, 10.0), _reals(minimum=0.0, strict=True), "1/m, 1/rad",
                                        "W_per gains 1/(allowed h, allowed alpha): 0.1 m and 0.1 rad; "
                                        "2 values when the problem has [sensors]")
    dist_gain: float = _key(0.1, _real(minimum=0.0), "rad", "size of the command disturbance input (0 = none)")

    def _check_together(self) -> None:
        for w in ("act", "noise", "per"):
            _proper_stable(f"weights.{w}", getattr(self, f"{w}_num"), getattr(self, f"{w}_den"))

    @property
    def act(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(numerator, denominator)`` of W_act."""
        return (self.act_num, self.act_den)

    @property
    def noise(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(numerator, denominator)`` of W_noise."""
        return (self.noise_num, self.noise_den)

    @property
    def per(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(numerator, denominator)`` of the W_per shape."""
        return (self.per_num, self.per_den)

    def transfer_functions(self):
        """``(W_act, W_noise, W_per_shape)`` as ``control.TransferFunction`` (SISO)."""
        import control

        return tuple(control.tf(list(n), list(d)) for n, d in (self.act, self.noise, self.per))


# ----------------------------------------------------------------------------------------
# [design]
# ----------------------------------------------------------------------------------------
_POS = _real(minimum=0.0, strict=True)
_NONNEG = _real(minimum=0.0)


@dataclass(frozen=True)
class DesignSettings(Section):
    """Design point and study settings (Table 1, section 7). Attributes are the ``[design]`` keys."""

    SECTION: ClassVar[str] = "design"

    speed: float = _key(23.0, _POS, "m/s", "design speed V_d (Table 1)")
    delay: float = _key(0.014, _NONNEG, "s", "design delay tau_d (Table 1)")
    pade_order: int = _key(2, _int(0, 8), "-", "Pade order of the delay in the synthesis plant (eq. 41; 0 = none)")
    rfa_lags: int = _key(6, _int(1), "-", "lag states n_a of the minimum-state RFA (section 7.2)")
    rfa_a2: bool = _key(True, _bool, "-", "keep the A2 s_bar^2 term of the RFA")
    controller_order: int = _key(5, _int(1), "-", "reduced / tuned controller order (Appendix H)")
    check_speeds: tuple[float, ...] = _key((10.0, 19.0, 21.0, 23.0), _reals(minimum=0.0, strict=True), "m/s",
                                           "closed-loop checks of the full-order controller")
    delay_speeds: tuple[float, ...] = _key((20.0, 21.0, 22.0, 23.0), _reals(minimum=0.0, strict=True), "m/s",
                                           "speeds of the critical delays (fig. 13)")
    synthesis: str = _key("lmi", _choice(SYNTHESIS_METHODS), "-",
                          '"lmi" (cvxpy + Clarabel, ~20 s on the seed wing, cost ~ n^6: minutes above ~40 states; '
                          'Riccati as the report\'s cross-check) or "riccati" (control.hinfsyn, seconds); both certified alike')
    lmi_backoff: float = _key(0.003, _POS, "-",
                              "LMI synthesis: the delivered controller's level gamma_b = (1 + lmi_backoff) gamma_opt "
                              "(hinf_lmi's backoff; docs/synthesis.md)")
    lmi_controller: str = _key("central", _choice(LMI_CONTROLLERS), "-",
                               'LMI synthesis, the delivered full-order controller: "central" = the Glover-Doyle central '
                               'controller at gamma_b (unique and continuous in the plant; the LMI\'s own if the plant is '
                               'not regular or it fails) or "lmi" = hinf_lmi\'s reconstruction (one point of the suboptimal '
                               'set, which rounding picks: docs/pipeline.md, "Reproducibility")')
    tune: bool = _key(True, _bool, "-", "run the delay-aware fixed-order tuning (stage 9)")
    tune_speeds: tuple[float, ...] = _key((20.0, 21.0, 22.0, 23.0), _reals(minimum=0.0, strict=True), "m/s",
                                          "margin speeds of requirement (b)")
    tune_delays: tuple[float, ...] = _key((0.014,), _reals(minimum=0.0), "s",
                                          "the first is tau_d of requirements (a) and (c)")
    tune_margin: float = _key(0.02, _NONNEG, "1/s", "decay rate delta required at tau_d and tau = 0")
    tune_check_speeds: tuple[float, ...] = _key(
        (0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0),
        _reals(minimum=0.0, strict=True), "m/s",
        "speeds of requirement (a) (stable at tau_d); refined to a 0.5 m/s grid between their extremes")
    tune_margin_factor: float = _key(1.5, _POS, "-",
                                     "required critical delay at tune_speeds = factor x that of the reduced controller")
    tune_hinf_factor: float = _key(1.2, _POS, "-",
                                   "(c): exact-delay H-inf at V_d within factor x the full-order gamma (reported)")
    tune_rounds: int = _key(3, _int(1), "-", "cutting-plane rounds (violated check scenarios added)")
    tune_time_limit: float = _key(0.0, _NONNEG, "s",
                                  "wall-time cap of the optimiser; 0 = none (the iteration budget alone decides, "
                                  "so results do not depend on machine load)")
    tune_method: str = _key("epigraph", _choice(TUNE_METHODS), "-",
                            '"epigraph" (SQP on the local peaks; the only method since the barrier methods '
                            'were removed)')
    tune_epigraph_iter: int = _key(300, _int(1), "-", "outer iterations of the epigraph SQP per round")
    tune_margin_model: str = _key("interval", _choice(TUNE_MARGIN_MODELS), "-",
                                  'how the SQP sees (b): "interval" (max over tau <= tau_req of Re lambda; the only '
                                  'model since the tau_c rows were removed)')


# ----------------------------------------------------------------------------------------
# the names the stages call
# ----------------------------------------------------------------------------------------
def actuator_settings(problem) -> ActuatorSettings:
    """``problem.actuators`` (validated when the problem was loaded)."""
    return problem.actuators


def weight_settings(problem) -> WeightSettings:
    """``problem.weights`` (validated when the problem was loaded)."""
    return problem.weights


def design_settings(problem) -> DesignSettings:
    """``problem.design`` (validated when the problem was loaded)."""
    return problem.design

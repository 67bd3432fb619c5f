"""``asedesign synthesize [PROBLEM.toml]``: H-infinity controller of the wing at V_d (section 5)."""
from __future__ import annotations

from ._stage import add_common, dump, run_until

NAME = "synthesize"
HELP = "H-infinity synthesis at the design point (--lmi: cvxpy + Clarabel; --riccati: hinfsyn), certified; checks over speed"


def add_arguments(parser) -> None:
    add_common(parser)


def run(args) -> dict:
    S = run_until(args, "synthesis")
    sy = S["synthesis"]
    args.echo(dump(sy))
    return {"gamma": sy["gamma"], "controller_order": sy["controller_order"],
            "closed_loop_hinf": sy["closed_loop_hinf"], "solver": sy["solver"], "solve_s": sy["solve_s"],
            "status": sy["status"], "stable_at_speeds_m_s": sy["stable_at_speeds_m_s"],
            "gamma_opt": sy.get("gamma_opt"), "source": sy.get("source"),
            "lmi_reconstruction": sy.get("lmi_reconstruction")}

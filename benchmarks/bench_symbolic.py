"""A system from its Lagrangian (hybrid.symbolic) against the hand-written one, same run.

Two tables. (1) Simulation: the double pendulum against a wall built by
``lagrangian_system`` from L = T − V against ``systems.pendulum.pendulum_wall`` (CPU time, best
of `repeat`; the acceptance bound is a ratio of at most 1.5), with the largest difference of
their impact times. (2) ``pm.jacobian`` (variational) on the pendulum's impact map with the
exact field Jacobian that the front end generates against the default central differences of
the field (the same system without ``field_jacobian``): time, and error against a reference
computed with the exact Jacobian at rtol = 1e-13 (so that the integration error is negligible).
"""

from __future__ import annotations

import dataclasses

import numpy as np

import hybrid
from benchmarks import SMOKE, best_cpu
from systems.pendulum import pendulum_wall


def _pendulum_from_lagrangian(wall):
    import sympy as sp
    from sympy.physics.mechanics import dynamicsymbols

    from hybrid.symbolic import Gap, lagrangian_system

    t = dynamicsymbols._t
    th1, th2 = dynamicsymbols("theta1 theta2")
    x1, y1 = sp.sin(th1), -sp.cos(th1)
    x2, y2 = x1 + sp.sin(th2), y1 - sp.cos(th2)
    T = (x1.diff(t) ** 2 + y1.diff(t) ** 2 + x2.diff(t) ** 2 + y2.diff(t) ** 2) / 2
    V = 9.81 * (y1 + y2)
    gap = Gap(wall - x2, hybrid.Newton(0.8), "wall", contact_point=(x2, y2))
    return lagrangian_system(T - V, [th1, th2], t, constraints=[gap])


def _simulation(repeat, t_end):
    hand = pendulum_wall(0.8, wall=0.3)
    sym = _pendulum_from_lagrangian(0.3)
    run = {name: best_cpu(lambda s=s: hybrid.simulate(s, q0=[0.0, 0.0], v0=[2.0, 3.0],
                                                       t_span=(0.0, t_end)), repeat=repeat)
           for name, s in (("hand", hand), ("lagrangian", sym))}
    (t_h, tr_h), (t_s, tr_s) = run["hand"], run["lagrangian"]
    k = min(len(tr_h.impacts), len(tr_s.impacts))
    dt = max(abs(a.t - b.t) for a, b in zip(tr_h.impacts[:k], tr_s.impacts[:k]))
    ratio = t_s / t_h
    return ["| run | impacts (hand / L) | hand [s] | from L [s] | from L / hand | bound | "
            "max abs(Δ impact time) |", "|---|---|---|---|---|---|---|",
            f"| t ∈ [0, {t_end:g}] | {len(tr_h.impacts)} / {len(tr_s.impacts)} | {t_h:.3f} | "
            f"{t_s:.3f} | {ratio:.2f} | 1.5 ({'met' if ratio <= 1.5 else 'NOT MET'}) | "
            f"{dt:.1e} |"], sym


def _jacobian(sym, repeat):
    differences = dataclasses.replace(sym, field_jacobian=None)
    pm = hybrid.PoincareMap(sym, hybrid.ImpactSection(0))
    pt = tuple(pm(0.0, [0.0, 0.0], [2.0, 3.0]))
    ref = hybrid.PoincareMap(sym, hybrid.ImpactSection(0), rtol=1e-13, atol=1e-15).jacobian(*pt)
    rows = ["| field Jacobian | pm.jacobian [ms] | max abs(J − J_ref) / max abs(J_ref) |",
            "|---|---|---|"]
    for name, s in (("exact (hybrid.symbolic)", sym), ("central differences", differences)):
        pm_s = hybrid.PoincareMap(s, hybrid.ImpactSection(0))
        cost, J = best_cpu(pm_s.jacobian, *pt, repeat=repeat)
        err = np.abs(J - ref).max() / np.abs(ref).max()
        rows.append(f"| {name} | {1e3 * cost:.1f} | {err:.1e} |")
    return rows


def main(repeat: int = 1 if SMOKE else 3) -> str:
    """The two markdown tables (best of `repeat` runs each)."""
    try:
        import sympy  # noqa: F401
    except ImportError:
        return "skipped: sympy (the `symbolic` extra) is not installed"
    sim, sym = _simulation(repeat, 5.0 if SMOKE else 60.0)
    return "\n".join(sim + [""] + _jacobian(sym, repeat))


if __name__ == "__main__":
    print(main())

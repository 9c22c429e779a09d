"""Cost of a return map's Jacobian: variational (with saltation) vs central differences.

For each system: the time of one map evaluation pm(t, q, v), of pm.jacobian(method=
"variational") and of method="fd", all measured in this run (best of `repeat`), with the
ratios and the largest difference between the two Jacobians.
"""

from __future__ import annotations

import time

import numpy as np

import hybrid
from benchmarks import SMOKE
from systems.bouncing_ball import period_m_orbit, vibrating_table
from systems.pendulum import pendulum_wall


def _best(fun, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fun()
        best = min(best, time.perf_counter() - t0)
    return best


def _cases():
    o = period_m_orbit(0.5, 1.3, 1)
    table = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0))
    yield "vibrating table (d = 2), period-1 point", table, (o.t, [o.height], [o.v_plus])
    pend = pendulum_wall(0.8, wall=0.3)
    pm = hybrid.PoincareMap(pend, hybrid.ImpactSection(0))
    yield "double pendulum, A(q) (d = 3), impact section", pm, tuple(pm(0.0, [0.0, 0.0],
                                                                          [2.0, 3.0]))


def main(repeat: int = 1 if SMOKE else 3) -> str:
    """The markdown table of the Jacobian costs (best of `repeat` runs each)."""
    rows = ["| system | pm(...) [ms] | variational [ms] | fd [ms] | variational / pm | "
            "variational / fd | max abs(J_var − J_fd) |",
            "|---|---|---|---|---|---|---|"]
    for name, pm, pt in _cases():
        t_map = _best(lambda pm=pm, pt=pt: pm(*pt), repeat)
        t_var = _best(lambda pm=pm, pt=pt: pm.jacobian(*pt), repeat)
        t_fd = _best(lambda pm=pm, pt=pt: pm.jacobian(*pt, method="fd"), repeat)
        err = np.abs(pm.jacobian(*pt) - pm.jacobian(*pt, method="fd")).max()
        rows.append(f"| {name} | {1e3 * t_map:.1f} | {1e3 * t_var:.1f} | {1e3 * t_fd:.1f} | "
                    f"{t_var / t_map:.1f} | {t_var / t_fd:.2f} | {err:.1e} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())

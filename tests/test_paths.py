"""Every path of the engine gives the same impacts and statuses for every law (issue 20, 3).

Paths: simulate on scipy's steppers (DOP853), simulate with the closed-form flights
(ParabolicFlow), and simulate_ensemble (the vectorized exact flights of the same parabolas).
Paths that share the flights (closed form and ensemble) agree to 1e-12; the stepped path
agrees within its tolerance (rtol = 1e-10).
"""

from __future__ import annotations

import numpy as np
import pytest

import hybrid
from hybrid import (
    ContactHandling,
    CoulombImpact,
    EngineOptions,
    KelvinVoigt,
    Newton,
    ParabolicFlow,
    RoughImpact,
    Status,
    ViscousFriction,
)
from hybrid.relief import Sawtooth
from systems.bouncing_ball import vibrating_table
from systems.rigid_body import rod

LAWS = {
    "newton": Newton(0.7),
    "coulomb-poisson": CoulombImpact(0.5, 0.7),
    "coulomb-newton": CoulombImpact(0.5, 0.7, "newton"),
    "coulomb-stronge": CoulombImpact(0.5, 0.7, "stronge"),
    "rough-sawtooth": RoughImpact(Sawtooth(0.5), 0.7),
    "viscous": ViscousFriction(0.7, 0.3),
    "kelvin-voigt": KelvinVoigt(0.2, 1e4),
}

#: a rod tilted by 0.3 rad, moving sideways and spinning: its lower end lands obliquely
Q0, V0 = [0.0, 1.0, 0.3], [2.0, 0.0, 1.5]
STOP = EngineOptions(contact=ContactHandling.STOP)


def _first_impacts(system, path):
    if path == "ensemble":
        ens = hybrid.simulate_ensemble(system, np.array([Q0]), np.array([V0]), (0.0, 3.0),
                                       max_impacts=2, flow=ParabolicFlow(max_step=0.01))
        return ens.t[0], ens.v_plus[0], ens.constraint[0]
    kwargs = {"flow": ParabolicFlow(max_step=0.01)} if path == "parabolic" else {}
    traj = hybrid.simulate(system, Q0, V0, (0.0, 3.0), max_impacts=2, options=STOP, **kwargs)
    imps = [i for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING][:2]
    return (np.array([i.t for i in imps]), np.array([i.v_plus for i in imps]),
            np.array([i.constraint for i in imps]))


def _law_supported(law):
    try:
        rod(1.0, 1.0, law=law)
    except ValueError as err:  # pragma: no cover - a law that a planar rod cannot take
        pytest.skip(str(err))


#: pairs of paths and their agreement: (path, reference, atol of t, atol of v relative to
#: 1 + max |v|): the same exact flights to round-off; the stepped engine within its rtol
PAIRS = {
    "ensemble-vs-parabolic": ("ensemble", "parabolic", 1e-12, 1e-12),
    "numeric-vs-parabolic": ("numeric", "parabolic", 1e-9, 1e-8),
}


@pytest.mark.parametrize("pair", list(PAIRS))
@pytest.mark.parametrize("law", list(LAWS))
def test_every_path_applies_each_law_alike(law, pair):
    """The first two impacts of the rod on two paths: the same constraints, times and
    post-impact velocities (the ensemble once dropped the contact tangent: CoulombImpact's v⁺
    was (0.419, 0.694, −3.850) for (1.674, −0.379, −4.329))."""
    _law_supported(LAWS[law])
    path, ref, tol_t, tol_v = PAIRS[pair]
    system = rod(1.0, 1.0, law=LAWS[law])
    t_a, v_a, c_a = _first_impacts(system, path)
    t_b, v_b, c_b = _first_impacts(system, ref)
    assert np.array_equal(c_a[:2], c_b[:2])
    np.testing.assert_allclose(t_a[:2], t_b[:2], rtol=0, atol=tol_t)
    np.testing.assert_allclose(v_a[:2], v_b[:2], rtol=0, atol=tol_v * (1 + np.abs(v_b).max()))


def test_the_coulomb_rod_reproducer_of_issue_20():
    system = rod(1.0, 1.0, law=CoulombImpact(0.5, 0.7))
    _, v_e, _ = _first_impacts(system, "ensemble")
    _, v_p, _ = _first_impacts(system, "parabolic")
    np.testing.assert_allclose(v_e[0], v_p[0], atol=1e-12)
    # the sliding end's friction has turned the rod: not the frictionless jump
    _, v_newton, _ = _first_impacts(rod(1.0, 1.0, law=Newton(0.7)), "parabolic")
    assert np.max(np.abs(v_p[0] - v_newton[0])) > 0.1


@pytest.mark.parametrize(("r", "gamma"), [(0.5, 1.2), (0.8, 0.5)])
def test_chattering_ends_zeno_at_the_same_impact_on_every_path(r, gamma):
    """Issue 20, item 3: the ball on the table chatters to rest; simulate with
    ContactHandling.STOP and the ensemble end with Status.ZENO after the same impacts."""
    a = gamma * 9.81 / (2 * np.pi) ** 2
    system = vibrating_table(r, gamma)
    flow = ParabolicFlow(max_step=0.01)
    trajs = {
        "numeric": hybrid.simulate(system, [a + 0.3], [0.0], (0.0, 50.0), options=STOP),
        "parabolic": hybrid.simulate(system, [a + 0.3], [0.0], (0.0, 50.0), options=STOP,
                                     flow=flow),
    }
    ens = hybrid.simulate_ensemble(system, np.array([[a + 0.3]]), np.zeros((1, 1)),
                                   (0.0, 50.0), max_impacts=500, flow=flow)
    counts = {k: len(tr.impacts) for k, tr in trajs.items()}
    assert all(tr.status is Status.ZENO for tr in trajs.values()), counts
    assert ens.status[0] is Status.ZENO
    assert counts["numeric"] == counts["parabolic"] == ens.count[0], (counts, ens.count[0])
    t_ens = ens.t[0, :ens.count[0]]
    np.testing.assert_allclose(t_ens, [i.t for i in trajs["parabolic"].impacts], atol=1e-10)

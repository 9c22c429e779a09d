"""Every system of systems/ pickles (hybrid.sweep sends them to other processes)."""

import importlib
import inspect
import pickle
import pkgutil

import numpy as np
import pytest

import hybrid
import systems
from hybrid.relief import Sawtooth
from systems.bouncing_ball import fixed_floor, vibrating_table
from systems.impact_oscillator import free_response, impact_oscillator
from systems.pendulum import pendulum_wall
from systems.rigid_body import block, body, disc, rimless_wheel, rod
from systems.vibrating_bowl import RoughBowl, VibratingBowl

# (factory name, system, q0, v0, t_end): every function or class of systems/ that builds a
# MechanicalSystem (a bowl carries its system as `.system`)
CASES = [
    ("vibrating_table", lambda: vibrating_table(0.5, 3.2), [0.3], [1.0], 5.0),
    ("fixed_floor", lambda: fixed_floor(0.7), [1.0], [0.0], 3.0),
    ("pendulum_wall", lambda: pendulum_wall(0.8), [0.3, 0.2], [1.5, 0.0], 3.0),
    ("rod", lambda: rod(1.0, 1.0, 0.6, 0.3), [0.0, 0.8, 0.4], [0.2, 0.0, 1.0], 2.0),
    ("block", lambda: block(0.3, 0.2, 1.0, 0.5, load=[0.1, 0.0, 0.0]), [0.0, 0.6, 0.3],
     [0.0, 0.0, 0.5], 2.0),
    ("body", lambda: body([[0.0, -0.1]], 1.0, 0.1, 0.7), [0.0, 0.5, 0.2], [0.0, 0.0, 0.0],
     2.0),
    ("disc", lambda: disc(0.2, 1.0, hybrid.Newton(0.6)), [0.0, 0.5, 0.0], [0.3, 0.0, 1.0], 2.0),
    ("rimless_wheel", lambda: rimless_wheel(8, 1.0, 1.0, 0.1, 0.08, hybrid.CoulombImpact(10, 0),
                                            mu=10.0), [0.0, 1.0, 0.0], [1.0, 0.0, -1.0], 2.0),
    ("impact_oscillator", lambda: impact_oscillator(0.9 * free_response().amplitude),
     [0.0], [0.0], 20.0),
    ("cone_pendulum", lambda: _cone(), [1.0, 0.0], [0.0, 1.5], 2.0),
    ("VibratingBowl", lambda: VibratingBowl(2.0, 1.2, hybrid.Newton(0.8)).system,
     [0.1, 0.0, 0.5], [0.0, 0.1, 0.0], 20.0),
    ("RoughBowl", lambda: RoughBowl(2.0, 1.2, Sawtooth(0.4), 0.8).system, [0.1, 0.0, 0.5],
     [0.0, 0.1, 0.0], 20.0),
]
def _cone():
    pytest.importorskip("sympy")
    from systems.cone_pendulum import cone_pendulum
    return cone_pendulum(0.9)


#: public callables of systems/ that do not build a system
NOT_FACTORIES = {
    "exact_table_impacts", "flight_errors", "floor_impact_times", "period_m_orbit",
    "period_m_stability_interval",
    "PeriodicOrbitData", "energy", "tip_position", "impact_coefficients", "AxialOrbit",
    "MultiplierKind", "bob_position", "Paraboloid", "Shape", "SphericalCap", "centered_gamma",
    "critical_curvature", "impact_parameters", "law_parameters", "stability_bound",
    "transverse_matrix", "vertical_band", "vertical_matrix", "check_dim", "check_m",
    "FreeResponse", "ImpactingOrbit", "free_response", "grazing_distance", "period_one_orbit",
    "period_doubling_distance", "flight_peak", "flight_grazing_stop",
}


def _name(case):
    return case.values[0] if hasattr(case, "values") else case[0]


@pytest.mark.parametrize("name, make, q0, v0, t_end", CASES, ids=[_name(c) for c in CASES])
def test_a_pickled_system_simulates_identically(name, make, q0, v0, t_end):
    system = make()
    copy = pickle.loads(pickle.dumps(system))
    a, b = (hybrid.simulate(s, q0, v0, (0.0, t_end), max_impacts=10) for s in (system, copy))
    assert len(a.impacts) > 0
    assert np.array_equal(a.impact_times, b.impact_times)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)


def test_a_bowl_pickles_with_its_system():
    bowl = RoughBowl(2.0, 1.2, Sawtooth(0.4), 0.8)
    copy = pickle.loads(pickle.dumps(bowl))
    assert copy == bowl and copy.system.period == bowl.system.period


def test_every_factory_of_systems_is_covered():
    """A new public callable in systems/ must be added to CASES (or to NOT_FACTORIES)."""
    names = set()
    for mod in pkgutil.walk_packages(systems.__path__, "systems."):
        module = importlib.import_module(mod.name)
        for n in getattr(module, "__all__", []):
            if callable(getattr(module, n)) and not inspect.ismodule(getattr(module, n)):
                names.add(n)
    assert names - NOT_FACTORIES == {_name(c) for c in CASES}

"""The bad-input census (issue 9 item 7): every public constructor and function, given a wrong
type, shape, NaN, an out-of-range value, a boolean or a string, raises a ValueError or
TypeError whose message names the offending argument. One case per parameter id.

Corrupt, truncated and foreign trajectory files are in tests/test_io.py.
"""

import math

import numpy as np
import pytest

import hybrid
from hybrid import relief
from systems import bouncing_ball as bb
from systems import pendulum as pe
from systems import rough_plane as rp
from systems import vibrating_bowl as vb

NAN = math.nan


# --------------------------------------------------------------------------- building blocks
def floor_system(law=None):
    return bb.fixed_floor(0.5) if law is None else hybrid.MechanicalSystem(
        np.eye(1), lambda t, q, v: np.array([-9.81]),
        [hybrid.Constraint(lambda t, q: q[0], lambda t, q: np.array([1.0]), law=law)])


def plane_system():
    """A point mass in the plane above the floor y ≥ 0."""
    floor = hybrid.Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                              law=hybrid.Newton(0.5), name="floor")
    return hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -9.81]), [floor])


def run(**kwargs):
    args = {"system": floor_system(), "q0": [1.0], "v0": [0.0], "t_span": (0.0, 1.0)}
    args.update(kwargs)
    return hybrid.simulate(**args)


def table_map(**kwargs):
    return hybrid.PoincareMap(bb.vibrating_table(0.5, 2.0), hybrid.ImpactSection(0), **kwargs)


def stroboscopic_map():
    return hybrid.PoincareMap(bb.vibrating_table(0.5, 2.0), hybrid.StroboscopicSection(1.0))


def table_orbit():
    orb = bb.period_m_orbit(0.5, 2.0)
    return hybrid.find_periodic_orbit(table_map(), orb.t, [orb.height], [orb.v_plus])


def continuation(**kwargs):
    args = {"make_map": lambda p: hybrid.PoincareMap(bb.vibrating_table(0.5, p),
                                                     hybrid.ImpactSection(0)),
            "parameter_range": (2.0, 2.2), "orbit": table_orbit(), "max_points": 3}
    args.update(kwargs)
    return hybrid.continue_orbit(**args)


def bowl(**kwargs):
    args = {"rho": 1.0, "gamma": 1.0, "law": hybrid.Newton(0.5), "dim": 3}
    args.update(kwargs)
    return vb.VibratingBowl(**args)


def event(function, **kwargs):
    return run(events=[hybrid.Event(function, **kwargs)])


SAW = relief.Sawtooth(0.5)
GOOD_A = np.eye(2)
GOOD_GRAD = np.array([0.0, 1.0])
GOOD_V = np.array([1.0, -1.0])


def case(id, thunk, match):
    return pytest.param(thunk, match, id=id)


CASES = [
    # ------------------------------------------------------------------ impact laws
    case("Newton-e-bool", lambda: hybrid.Newton(True), "`e`"),
    case("Newton-e-str", lambda: hybrid.Newton("0.5"), "`e`"),
    case("Newton-e-nan", lambda: hybrid.Newton(NAN), "`e`"),
    case("Newton-e-above-1", lambda: hybrid.Newton(1.3), "`e`"),
    case("Newton-e-negative", lambda: hybrid.Newton(-0.1), "`e`"),
    case("Newton-e-array", lambda: hybrid.Newton([0.5]), "`e`"),
    case("Newton-e-None", lambda: hybrid.Newton(None), "`e`"),
    case("Viscous-kappa-bool", lambda: hybrid.ViscousFriction(True, 0.1), "`kappa`"),
    case("Viscous-kappa-nan", lambda: hybrid.ViscousFriction(NAN, 0.1), "`kappa`"),
    case("Viscous-lam-str", lambda: hybrid.ViscousFriction(0.5, "x"), "`lam`"),
    case("Viscous-lam-above-2", lambda: hybrid.ViscousFriction(0.5, 2.5), "`lam`"),
    case("Rough-relief-float", lambda: hybrid.RoughImpact(0.5), "`relief`"),
    case("Rough-relief-class", lambda: hybrid.RoughImpact(relief.Sawtooth), "`relief`"),
    case("Rough-e-bool", lambda: hybrid.RoughImpact(SAW, True), "`e`"),
    case("Rough-e-above-1", lambda: hybrid.RoughImpact(SAW, 1.5), "`e`"),
    case("Rough-on-1-dof-constraint",
         lambda: run(system=floor_system(hybrid.RoughImpact(SAW, 0.5))), "RoughImpact.*n ≥ 2"),
    case("KV-k-bool", lambda: hybrid.KelvinVoigt(True, 10.0), "`k`"),
    case("KV-k-one", lambda: hybrid.KelvinVoigt(1.0, 10.0), "`k`"),
    case("KV-k-str", lambda: hybrid.KelvinVoigt("0.1", 10.0), "`k`"),
    case("KV-stiffness-str", lambda: hybrid.KelvinVoigt(0.1, "stiff"), "`stiffness`"),
    case("KV-stiffness-negative", lambda: hybrid.KelvinVoigt(0.1, -1.0), "`stiffness`"),
    case("KV-stiffness-bool", lambda: hybrid.KelvinVoigt(0.1, True), "`stiffness`"),
    case("KV-stiffness-nan", lambda: hybrid.KelvinVoigt(0.1, NAN), "`stiffness`"),
    case("KV-rtol-str", lambda: hybrid.KelvinVoigt(0.1, 10.0, rtol="x"), "`rtol`"),
    case("KV-rtol-bool", lambda: hybrid.KelvinVoigt(0.1, 10.0, rtol=True), "`rtol`"),
    case("KV-relief-sawtooth", lambda: hybrid.KelvinVoigt(0.1, 10.0, relief=SAW), "`relief`"),
    case("KV-max-micro-impacts-bool",
         lambda: hybrid.KelvinVoigt(0.1, 10.0, max_micro_impacts=True), "`max_micro_impacts`"),
    case("KV-max-micro-impacts-zero",
         lambda: hybrid.KelvinVoigt(0.1, 10.0, max_micro_impacts=0), "`max_micro_impacts`"),
    case("kv-restitution-str", lambda: hybrid.kelvin_voigt_restitution("x"), "`k`"),
    case("kv-restitution-nan", lambda: hybrid.kelvin_voigt_restitution(NAN), "`k`"),
    case("kv-restitution-bool", lambda: hybrid.kelvin_voigt_restitution(True), "`k`"),
    case("law-call-zero-gradient",
         lambda: hybrid.Newton(0.5)(GOOD_A, [0.0, 0.0], GOOD_V), "grad"),
    case("law-call-v-wrong-shape", lambda: hybrid.Newton(0.5)(GOOD_A, GOOD_GRAD, [1.0]), "`v_rel`"),
    case("law-call-v-nan", lambda: hybrid.Newton(0.5)(GOOD_A, GOOD_GRAD, [NAN, 1.0]), "`v_rel`"),
    case("law-call-v-str", lambda: hybrid.Newton(0.5)(GOOD_A, GOOD_GRAD, "ab"), "`v_rel`"),
    case("law-call-A-indefinite",
         lambda: hybrid.Newton(0.5)(-GOOD_A, GOOD_GRAD, GOOD_V), "`A`|mass"),
    case("law-call-A-wrong-shape",
         lambda: hybrid.Newton(0.5)(np.eye(3), GOOD_GRAD, GOOD_V), "`A`|grad|mass"),
    case("law-jacobian-v-nan",
         lambda: hybrid.Newton(0.5).jacobian(GOOD_A, GOOD_GRAD, [NAN, 1.0]), "`v_rel`"),
    case("law-check-dimension-bool",
         lambda: hybrid.RoughImpact(SAW, 0.5).check_dimension(True), "`n`"),

    # ------------------------------------------------------------------ reliefs
    case("Sawtooth-slope-str", lambda: relief.Sawtooth("x"), "`slope`"),
    case("Sawtooth-slope-nan", lambda: relief.Sawtooth(NAN), "`slope`"),
    case("Sawtooth-slope-negative", lambda: relief.Sawtooth(-1.0), "`slope`"),
    case("Sawtooth-slope-bool", lambda: relief.Sawtooth(True), "`slope`"),
    case("ConstantSlope-nodes-bool", lambda: relief.ConstantSlope(0.5, nodes=True), "`nodes`"),
    case("ConstantSlope-nodes-fraction", lambda: relief.ConstantSlope(0.5, nodes=7.5), "`nodes`"),
    case("beckmann-roughness-zero", lambda: relief.SlopeDistribution.beckmann(0.0), "`roughness`"),
    case("ggx-roughness-str", lambda: relief.SlopeDistribution.ggx("x"), "`roughness`"),
    case("SlopeDistribution-model-str", lambda: relief.SlopeDistribution("cauchy", 0.3), "`model`"),
    case("Profile-height-float", lambda: relief.Profile(3.0, 1.0), "`height`"),
    case("Profile-period-zero", lambda: relief.Profile(np.sin, 0.0), "`period`"),
    case("Profile-resolution-bool",
         lambda: relief.Profile(np.sin, 1.0, resolution=True), "`resolution`"),
    case("sinusoid-max-slope-nan", lambda: relief.Profile.sinusoid(NAN), "`max_slope`"),
    case("gaussian-modes-bool", lambda: relief.Profile.gaussian(0.3, modes=True), "`modes`"),
    case("mean-jump-tan-beta-nan", lambda: SAW.mean_jump(NAN), "`tan_beta`"),
    case("mean-jump-tan-beta-str", lambda: SAW.mean_jump("x"), "`tan_beta`"),
    case("mean-jump-dim-1", lambda: SAW.mean_jump(0.5, dim=1), "`dim`"),
    case("mean-jump-dim-bool", lambda: SAW.mean_jump(0.5, dim=True), "`dim`"),
    case("moments-dim-fraction", lambda: SAW.moments(dim=2.5), "`dim`"),

    # ------------------------------------------------------------------ constraints, systems
    case("Constraint-gap-float", lambda: hybrid.Constraint(1.0, lambda t, q: q), "`gap`"),
    case("Constraint-gradient-None", lambda: hybrid.Constraint(lambda t, q: q[0], None),
         "`gradient`"),
    case("Constraint-velocity-float",
         lambda: hybrid.Constraint(lambda t, q: q[0], lambda t, q: q, velocity=0.0), "`velocity`"),
    case("Constraint-law-class",
         lambda: hybrid.Constraint(lambda t, q: q[0], lambda t, q: q, law=hybrid.Newton), "`law`"),
    case("Constraint-name-int",
         lambda: hybrid.Constraint(lambda t, q: q[0], lambda t, q: q, name=3), "`name`"),
    case("Constraint-vectorized-str",
         lambda: hybrid.Constraint(lambda t, q: q[0], lambda t, q: q, vectorized="no"),
         "`vectorized`"),
    case("System-mass-0x0", lambda: hybrid.MechanicalSystem(np.zeros((0, 0)), lambda t, q, v: q),
         "`mass`"),
    case("System-mass-not-square",
         lambda: hybrid.MechanicalSystem(np.ones((2, 3)), lambda t, q, v: q), "`mass`"),
    case("System-mass-not-symmetric",
         lambda: hybrid.MechanicalSystem([[1.0, 0.5], [0.0, 1.0]], lambda t, q, v: q), "`mass`"),
    case("System-mass-indefinite",
         lambda: hybrid.MechanicalSystem(-np.eye(2), lambda t, q, v: q), "`mass`"),
    case("System-mass-nan",
         lambda: hybrid.MechanicalSystem([[NAN]], lambda t, q, v: q), "`mass`"),
    case("System-mass-str", lambda: hybrid.MechanicalSystem("heavy", lambda t, q, v: q), "`mass`"),
    case("System-mass-bool", lambda: hybrid.MechanicalSystem(True, lambda t, q, v: q), "`mass`"),
    case("System-force-array", lambda: hybrid.MechanicalSystem(np.eye(1), np.zeros(1)), "`force`"),
    case("System-constraints-int",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, 3), "`constraints`"),
    case("System-constraints-item",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, [3]), "`constraints"),
    case("System-period-str",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, period="x"), "`period`"),
    case("System-period-zero",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, period=0.0), "`period`"),
    case("System-period-nan",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, period=NAN), "`period`"),
    case("System-period-bool",
         lambda: hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q, period=True), "`period`"),
    case("System-mass-callable-wrong-shape",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(lambda t, q: np.eye(2),
                                                         lambda t, q, v: -q), [1.0], [0.0],
                                 (0.0, 1.0)), "`mass`"),
    case("System-force-wrong-shape",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.zeros(2)),
                                 [1.0], [0.0], (0.0, 1.0)), "`force`"),
    case("System-force-nan",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: q * NAN),
                                 [1.0], [0.0], (0.0, 1.0)), "`force`"),
    case("Constraint-gap-vector",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(
             np.eye(2), lambda t, q, v: -q,
             [hybrid.Constraint(lambda t, q: q, lambda t, q: np.ones(2))]),
             [1.0, 1.0], [0.0, 0.0], (0.0, 1.0)), "`gap`"),
    case("Constraint-gradient-wrong-shape",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(
             np.eye(2), lambda t, q, v: -q,
             [hybrid.Constraint(lambda t, q: q[0] + 2, lambda t, q: np.ones(3))]),
             [1.0, 1.0], [0.0, 0.0], (0.0, 1.0)), "`gradient`"),
    case("Constraint-moving-without-velocity",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(
             np.eye(1), lambda t, q, v: -q,
             [hybrid.Constraint(lambda t, q: q[0] + 2 - np.sin(t), lambda t, q: np.ones(1))]),
             [1.0], [0.0], (0.0, 1.0)), "`velocity"),

    # ------------------------------------------------------------------ simulate
    case("simulate-system-str", lambda: run(system="ball"), "`system`"),
    case("simulate-q0-wrong-shape", lambda: run(q0=[1.0, 2.0]), "`q0`"),
    case("simulate-q0-nan", lambda: run(q0=[NAN]), "`q0`"),
    case("simulate-q0-str", lambda: run(q0="up"), "`q0`"),
    case("simulate-q0-inside-constraint", lambda: run(q0=[-0.5]), "`q0`"),
    case("simulate-v0-inf", lambda: run(v0=[math.inf]), "`v0`"),
    case("simulate-v0-matrix", lambda: run(v0=[[0.0]]), "`v0`"),
    case("simulate-t-span-reversed", lambda: run(t_span=(1.0, 0.0)), "`t_span`"),
    case("simulate-t-span-nan", lambda: run(t_span=(0.0, NAN)), "`t_span`"),
    case("simulate-t-span-str", lambda: run(t_span="ab"), "`t_span`"),
    case("simulate-t-span-triple", lambda: run(t_span=(0.0, 1.0, 2.0)), "`t_span`"),
    case("simulate-t-span-bool", lambda: run(t_span=(False, True)), "`t_span`"),
    case("simulate-t-span-beyond-resolution", lambda: run(t_span=(1e16, 1e16 + 10.0)),
         "`t_span`"),
    case("simulate-max-impacts-bool", lambda: run(max_impacts=True), "`max_impacts`"),
    case("simulate-dense-int", lambda: run(dense=1), "`dense` must be a bool"),
    case("simulate-max-impacts-zero", lambda: run(max_impacts=0), "`max_impacts`"),
    case("simulate-max-impacts-fraction", lambda: run(max_impacts=2.5), "`max_impacts`"),
    case("simulate-method-unknown", lambda: run(method="Euler"), "`method`"),
    case("simulate-rtol-str", lambda: run(rtol="x"), "`rtol`"),
    case("simulate-rtol-negative", lambda: run(rtol=-1e-8), "`rtol`"),
    case("simulate-atol-nan", lambda: run(atol=NAN), "`atol`"),
    case("simulate-rtol-bool", lambda: run(rtol=True), "`rtol`"),
    case("simulate-events-single", lambda: run(events=hybrid.ImpactEvent(0)), "`events`"),
    case("simulate-events-item-int", lambda: run(events=[3]), "`events"),
    case("simulate-events-impact-index", lambda: run(events=[hybrid.ImpactEvent(4)]),
         "`events\\[0\\].constraint`"),
    case("simulate-flow-str", lambda: run(flow="rk4"), "`flow`"),
    case("simulate-options-dict", lambda: run(options={"project": False}), "`options`"),
    case("NumericFlow-method-int", lambda: hybrid.NumericFlow(method=4), "`method`"),
    case("NumericFlow-max-step-zero", lambda: hybrid.NumericFlow(max_step=0.0), "`max_step`"),
    case("NumericFlow-atol-str", lambda: hybrid.NumericFlow(atol="x"), "`atol`"),
    case("ParabolicFlow-max-step-negative", lambda: hybrid.ParabolicFlow(max_step=-1.0),
         "`max_step`"),
    case("ParabolicFlow-callable-mass",
         lambda: hybrid.simulate(hybrid.MechanicalSystem(lambda t, q: np.eye(1),
                                                         lambda t, q, v: -q), [1.0], [0.0],
                                 (0.0, 1.0), flow=hybrid.ParabolicFlow()), "`mass`"),
    case("EngineOptions-sample-spacing-str", lambda: hybrid.EngineOptions(sample_spacing="x"),
         "`sample_spacing`"),
    case("EngineOptions-sample-spacing-negative",
         lambda: hybrid.EngineOptions(sample_spacing=-1.0), "`sample_spacing`"),
    case("EngineOptions-grazing-rtol-str", lambda: hybrid.EngineOptions(grazing_rtol="x"),
         "`grazing_rtol`"),
    case("EngineOptions-grazing-rtol-one", lambda: hybrid.EngineOptions(grazing_rtol=1.0),
         "`grazing_rtol`"),
    case("EngineOptions-zeno-impacts-bool", lambda: hybrid.EngineOptions(zeno_impacts=True),
         "`zeno_impacts`"),
    case("EngineOptions-project-int", lambda: hybrid.EngineOptions(project=1), "`project`"),

    # ------------------------------------------------------------------ events
    case("Event-function-float", lambda: hybrid.Event(0.5), "`function`"),
    case("Event-direction-int", lambda: hybrid.Event(lambda t, q, v: q[0], 1), "`direction`"),
    case("Event-direction-str", lambda: hybrid.Event(lambda t, q, v: q[0], "rising"),
         "`direction`"),
    case("Event-terminal-bool", lambda: hybrid.Event(lambda t, q, v: q[0], terminal=True),
         "`terminal`"),
    case("Event-terminal-zero", lambda: hybrid.Event(lambda t, q, v: q[0], terminal=0),
         "`terminal`"),
    case("Event-name-int", lambda: hybrid.Event(lambda t, q, v: q[0], name=5), "`name`"),
    case("Event-returns-vector", lambda: event(lambda t, q, v: np.array([q[0], v[0]])),
         "`function`.*scalar"),
    case("Event-returns-nan", lambda: event(lambda t, q, v: NAN), "`function`.*finite"),
    case("Event-returns-nan-later", lambda: event(lambda t, q, v: NAN if t > 0.3 else q[0] - 2),
         "`function`.*finite"),
    case("Event-returns-str", lambda: event(lambda t, q, v: "high"), "`function`"),
    case("ImpactEvent-constraint-negative", lambda: hybrid.ImpactEvent(-1), "`constraint`"),
    case("ImpactEvent-constraint-bool", lambda: hybrid.ImpactEvent(True), "`constraint`"),
    case("ImpactEvent-constraint-float", lambda: hybrid.ImpactEvent(0.0), "`constraint`"),
    case("ImpactEvent-terminal-bool", lambda: hybrid.ImpactEvent(0, terminal=True), "`terminal`"),
    case("ImpactEvent-name-None", lambda: hybrid.ImpactEvent(0, name=None), "`name`"),

    # ------------------------------------------------------------------ trajectory
    case("traj-call-outside-span", lambda: run()(2.0), "`t`"),
    case("traj-call-nan", lambda: run()(NAN), "`t`"),
    case("traj-call-str", lambda: run()("late"), "`t`"),
    case("traj-contact-force-outside-span", lambda: run().contact_force(-1.0), "`t`"),
    case("traj-save-path-None", lambda: run().save(None), "`path`"),
    case("traj-load-None", lambda: hybrid.Trajectory.load(None), "`path`"),
    case("traj-load-int", lambda: hybrid.Trajectory.load(3), "`path`"),

    # ------------------------------------------------------------------ sections, maps
    case("ImpactSection-negative", lambda: hybrid.ImpactSection(-1), "`constraint`"),
    case("ImpactSection-bool", lambda: hybrid.ImpactSection(True), "`constraint`"),
    case("ImpactSection-float", lambda: hybrid.ImpactSection(0.0), "`constraint`"),
    case("ImpactSection-out-of-range",
         lambda: hybrid.PoincareMap(bb.fixed_floor(0.9), hybrid.ImpactSection(2))(0.0, [0.0],
                                                                                  [1.0]),
         "`constraint`"),
    case("Stroboscopic-period-str", lambda: hybrid.StroboscopicSection("x"), "`period`"),
    case("Stroboscopic-period-bool", lambda: hybrid.StroboscopicSection(True), "`period`"),
    case("Stroboscopic-period-negative", lambda: hybrid.StroboscopicSection(-1.0), "`period`"),
    case("Stroboscopic-phase-nan", lambda: hybrid.StroboscopicSection(1.0, NAN), "`phase`"),
    case("Stroboscopic-phase-str", lambda: hybrid.StroboscopicSection(1.0, "x"), "`phase`"),
    case("Section-function-None", lambda: hybrid.Section(None), "`function`"),
    case("Section-direction-str", lambda: hybrid.Section(lambda t, q, v: q[0], "up"),
         "`direction`"),
    case("PoincareMap-system-None",
         lambda: hybrid.PoincareMap(None, hybrid.ImpactSection(0)), "`system`"),
    case("PoincareMap-section-Event",
         lambda: hybrid.PoincareMap(bb.fixed_floor(0.5), hybrid.ImpactEvent(0)), "`section`"),
    case("PoincareMap-iterates-zero", lambda: table_map(iterates=0), "`iterates`"),
    case("PoincareMap-iterates-bool", lambda: table_map(iterates=True), "`iterates`"),
    case("PoincareMap-iterates-fraction", lambda: table_map(iterates=1.5), "`iterates`"),
    case("PoincareMap-max-time-str", lambda: table_map(max_time="x"), "`max_time`"),
    case("PoincareMap-max-time-negative", lambda: table_map(max_time=-1.0), "`max_time`"),
    case("PoincareMap-max-time-bool", lambda: table_map(max_time=True), "`max_time`"),
    case("PoincareMap-fd-step-str", lambda: table_map(fd_step="x"), "`fd_step`"),
    case("PoincareMap-fd-step-one", lambda: table_map(fd_step=1.0), "`fd_step`"),
    case("PoincareMap-rtol-str", lambda: table_map(rtol="x"), "`rtol`"),
    case("PoincareMap-atol-nan", lambda: table_map(atol=NAN), "`atol`"),
    case("PoincareMap-events", lambda: table_map(events=[]), "`events`"),
    case("PoincareMap-t-span", lambda: table_map(t_span=(0, 1)), "`t_span`"),
    case("PoincareMap-unknown-option", lambda: table_map(tolerance=1e-3), "tolerance"),
    case("pm-t-nan", lambda: table_map()(NAN, [0.1], [3.0]), "`t`"),
    case("pm-t-str", lambda: table_map()("noon", [0.1], [3.0]), "`t`"),
    case("pm-q-wrong-shape", lambda: table_map()(0.1, [0.1, 0.2], [3.0]), "`q`"),
    case("pm-v-nan", lambda: table_map()(0.1, [0.2], [NAN]), "`v`"),
    case("pm-impact-section-approaching",
         lambda: table_map()(0.0, [0.0], [-1.0]), "post-impact"),
    case("pm-impact-section-sticking",
         lambda: table_map()(0.0, [0.0], [2.0 * 9.81 / (2 * np.pi)]), "post-impact"),
    case("pm-jacobian-method", lambda: stroboscopic_map().jacobian(0.0, [0.5], [0.0], "exact"),
         "`method`"),
    case("chart-lift-wrong-shape",
         lambda: table_map().chart(0.25, [0.0 + 2.0 * 9.81 / (2 * np.pi) ** 2], [3.0]).lift(
             [1.0, 2.0, 3.0]), "`z`"),

    # ------------------------------------------------------------------ orbits, continuation
    case("find-orbit-pm-str", lambda: hybrid.find_periodic_orbit("map", 0.0, [0.1], [3.0]),
         "`pm`"),
    case("find-orbit-tol-str",
         lambda: hybrid.find_periodic_orbit(table_map(), 0.1, [0.1], [3.0], tol="x"), "`tol`"),
    case("find-orbit-tol-negative",
         lambda: hybrid.find_periodic_orbit(table_map(), 0.1, [0.1], [3.0], tol=-1.0), "`tol`"),
    case("find-orbit-maxiter-bool",
         lambda: hybrid.find_periodic_orbit(table_map(), 0.1, [0.1], [3.0], maxiter=True),
         "`maxiter`"),
    case("find-orbit-method",
         lambda: hybrid.find_periodic_orbit(table_map(), 0.1, [0.1], [3.0], method="newton"),
         "`method`"),
    case("continue-make-map-str", lambda: continuation(make_map="table"), "`make_map`"),
    case("continue-range-nan", lambda: continuation(parameter_range=(2.0, NAN)),
         "`parameter_range`"),
    case("continue-orbit-none", lambda: continuation(orbit=None), "`orbit`"),
    case("continue-tol-str", lambda: continuation(tol="x"), "`tol`"),
    case("continue-max-points-bool", lambda: continuation(max_points=True), "`max_points`"),
    case("continue-detect-unknown", lambda: continuation(detect=["cusp"]), "`detect`"),
    case("continue-step-str", lambda: continuation(step="x"), "`step`"),

    # ------------------------------------------------------------------ systems
    case("table-restitution-bool", lambda: bb.vibrating_table(True, 2.0), "`restitution`"),
    case("table-restitution-str", lambda: bb.vibrating_table("x", 2.0), "`restitution`"),
    case("table-gamma-str", lambda: bb.vibrating_table(0.5, "x"), "`gamma`"),
    case("table-gamma-nan", lambda: bb.vibrating_table(0.5, NAN), "`gamma`"),
    case("table-gamma-negative", lambda: bb.vibrating_table(0.5, -1.0), "`gamma`"),
    case("table-omega-bool", lambda: bb.vibrating_table(0.5, 2.0, omega=True), "`omega`"),
    case("table-g-zero", lambda: bb.vibrating_table(0.5, 2.0, g=0.0), "`g`"),
    case("table-law-float", lambda: bb.vibrating_table(0.5, 2.0, law=0.5), "`law`"),
    case("floor-restitution-above-1", lambda: bb.fixed_floor(1.5), "`restitution`"),
    case("floor-g-str", lambda: bb.fixed_floor(0.5, g="x"), "`g`"),
    case("floor-times-height-negative", lambda: bb.floor_impact_times(-1.0, 0.5, 3), "`height`"),
    case("floor-times-count-bool", lambda: bb.floor_impact_times(1.0, 0.5, True), "`count`"),
    case("floor-times-velocity-str",
         lambda: bb.floor_impact_times(1.0, 0.5, 3, velocity="x"), "`velocity`"),
    case("floor-times-t0-nan", lambda: bb.floor_impact_times(1.0, 0.5, 3, t0=NAN), "`t0`"),
    case("exact-impacts-t0-str",
         lambda: bb.exact_table_impacts(0.5, 2.0, "x", 1.0, 0.0, 3), "`t0`"),
    case("exact-impacts-z0-nan",
         lambda: bb.exact_table_impacts(0.5, 2.0, 0.0, NAN, 0.0, 3), "`z0`"),
    case("exact-impacts-w0-inf",
         lambda: bb.exact_table_impacts(0.5, 2.0, 0.0, 1.0, math.inf, 3), "`w0`"),
    case("exact-impacts-count-zero",
         lambda: bb.exact_table_impacts(0.5, 2.0, 0.0, 1.0, 0.0, 0), "`count`"),
    case("exact-impacts-z0-below", lambda: bb.exact_table_impacts(0.5, 2.0, 0.0, -1.0, 0.0, 3),
         "`z0`"),
    case("period-orbit-m-bool", lambda: bb.period_m_orbit(0.5, 2.0, m=True), "`m`"),
    case("period-orbit-gamma-str", lambda: bb.period_m_orbit(0.5, "x"), "`gamma`"),
    case("period-orbit-gamma-nan", lambda: bb.period_m_orbit(0.5, NAN), "`gamma`"),
    case("period-orbit-gamma-too-small", lambda: bb.period_m_orbit(0.5, 0.5), "`gamma`"),
    case("period-orbit-omega-zero", lambda: bb.period_m_orbit(0.5, 2.0, omega=0.0), "`omega`"),
    case("stability-interval-m-zero", lambda: bb.period_m_stability_interval(0.5, 0), "`m`"),
    case("pendulum-restitution-above-1", lambda: pe.pendulum_wall(2.0), "`restitution`"),
    case("pendulum-wall-str", lambda: pe.pendulum_wall(wall="x"), "`wall`"),
    case("pendulum-wall-bool", lambda: pe.pendulum_wall(wall=True), "`wall`"),
    case("pendulum-lengths-one", lambda: pe.pendulum_wall(lengths=(1.0,)), "`lengths`"),
    case("pendulum-masses-negative", lambda: pe.pendulum_wall(masses=(1.0, -1.0)), "`masses`"),
    case("pendulum-g-bool", lambda: pe.pendulum_wall(g=True), "`g`"),
    case("pendulum-law-str", lambda: pe.pendulum_wall(law="newton"), "`law`"),
    case("pendulum-tip-q-scalar", lambda: pe.tip_position(1.0), "`q`"),
    case("pendulum-energy-v-shape", lambda: pe.energy([0.1, 0.2], [0.1]), "`v`"),
    case("pendulum-energy-g-str", lambda: pe.energy([0.1, 0.2], [0.1, 0.0], g="x"), "`g`"),
    case("rough-plane-law-str", lambda: rp.impact_coefficients("rough", 0.5), "`law`"),
    case("rough-plane-tan-beta-nan",
         lambda: rp.impact_coefficients(hybrid.RoughImpact(SAW, 0.5), NAN), "`tan_beta`"),
    case("rough-plane-dim-1",
         lambda: rp.impact_coefficients(hybrid.RoughImpact(SAW, 0.5), 0.5, dim=1), "`dim`"),
    case("rough-plane-dim-bool",
         lambda: rp.impact_coefficients(hybrid.RoughImpact(SAW, 0.5), 0.5, dim=True), "`dim`"),
    case("Paraboloid-rho-negative", lambda: vb.Paraboloid(-1.0), "`rho`"),
    case("SphericalCap-rho-str", lambda: vb.SphericalCap("x"), "`rho`"),
    case("bowl-rho-zero", lambda: bowl(rho=0.0), "`rho`"),
    case("bowl-gamma-negative", lambda: bowl(gamma=-1.0), "`gamma`"),
    case("bowl-gamma-bool", lambda: bowl(gamma=True), "`gamma`"),
    case("bowl-law-float", lambda: bowl(law=0.5), "`law`"),
    case("bowl-dim-4", lambda: bowl(dim=4), "`dim`"),
    case("bowl-dim-bool", lambda: bowl(dim=True), "`dim`"),
    case("bowl-omega-nan", lambda: bowl(omega=NAN), "`omega`"),
    case("bowl-shape-float", lambda: bowl(shape=1.0), "`shape`"),
    case("bowl-with-rho-negative", lambda: bowl().with_rho(-1.0), "`rho`"),
    case("bowl-axial-orbit-m-zero", lambda: bowl(gamma=3.0).axial_orbit(0), "`m`"),
    case("bowl-axial-guess-m-bool", lambda: bowl(gamma=3.0).axial_guess(True), "`m`"),
    case("RoughBowl-relief-float", lambda: vb.RoughBowl(1.0, 1.0, 0.5, 0.5), "`relief`"),
    case("RoughBowl-e-above-1", lambda: vb.RoughBowl(1.0, 1.0, SAW, 1.5), "`e`"),
    case("centered-gamma-kappa-above-1", lambda: vb.centered_gamma(1.5, 1), "`kappa`"),
    case("centered-gamma-m-zero", lambda: vb.centered_gamma(0.5, 0), "`m`"),
    case("stability-bound-lam-str", lambda: vb.stability_bound("x", 0.5, 1), "`lam`"),
    case("stability-bound-kappa-zero", lambda: vb.stability_bound(0.5, 0.0, 1), "`kappa`"),
    case("vertical-band-kappa-nan", lambda: vb.vertical_band(NAN, 1), "`kappa`"),
    case("impact-parameters-relief-str", lambda: vb.impact_parameters("saw", 0.5), "`relief`"),
    case("impact-parameters-e-bool", lambda: vb.impact_parameters(SAW, True), "`e`"),
    case("law-parameters-law-str", lambda: vb.law_parameters("newton"), "`law`"),
    case("transverse-matrix-inv-rho-str",
         lambda: vb.transverse_matrix(0.5, 0.5, 1, "x"), "`inv_rho`"),
    case("transverse-matrix-g-zero",
         lambda: vb.transverse_matrix(0.5, 0.5, 1, 1.0, g=0.0), "`g`"),
    case("vertical-matrix-gamma-str", lambda: vb.vertical_matrix(0.5, "x", 1), "`gamma`"),
    case("vertical-matrix-omega-nan",
         lambda: vb.vertical_matrix(0.5, 3.0, 1, omega=NAN), "`omega`"),
    case("critical-curvature-bowl-str", lambda: vb.critical_curvature("bowl", 1), "`bowl`"),
    case("critical-curvature-start-negative",
         lambda: vb.critical_curvature(bowl(gamma=3.0), 1, start=-1.0), "`start`"),
]


@pytest.mark.parametrize(("thunk", "match"), CASES)
def test_bad_input_is_a_clear_error_naming_the_argument(thunk, match):
    # a callback's bad output found in mid-run is a SimulationError (today a ValueError too)
    with pytest.raises((ValueError, TypeError, hybrid.SimulationError), match=match):
        thunk()


def test_error_inside_a_users_mass_keeps_its_cause():
    """Issue 9 item 8: the user's own error must stay visible (chained), not suppressed."""
    def mass(t, q):
        raise TypeError("bug in my mass matrix")

    system = hybrid.MechanicalSystem(mass, lambda t, q, v: -q)
    with pytest.raises(ValueError, match="`mass`") as info:
        hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0))
    assert isinstance(info.value.__cause__, TypeError)
    assert "bug in my mass matrix" in str(info.value.__cause__)


@pytest.mark.parametrize(("function", "match"), [
    pytest.param(lambda t, q, v: np.array([q[0], v[0]]), "real scalar; got shape \\(2,\\)",
                 id="vector"),
    pytest.param(lambda t, q, v: math.nan, "finite value; got nan", id="nan"),
    pytest.param(lambda t, q, v: None, "real scalar; got None", id="None"),
])
def test_section_function_with_bad_output_is_named(function, match):
    pm = hybrid.PoincareMap(bb.fixed_floor(0.9), hybrid.Section(function))
    with pytest.raises((ValueError, hybrid.SimulationError),
                       match=f"`function` of the Section must return a {match}"):
        pm(0.0, [1.0], [0.0])

"""hybrid.symbolic: systems from their Lagrangians against hand derivations and closed forms."""

import subprocess
import sys

import numpy as np
import pytest

sp = pytest.importorskip("sympy")  # the `symbolic` extra (in `dev`)

from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols  # noqa: E402

import hybrid  # noqa: E402
from hybrid.symbolic import Gap, lagrangian_system  # noqa: E402
from systems import bouncing_ball as bb  # noqa: E402
from systems import cone_pendulum as cp  # noqa: E402
from systems import rigid_body  # noqa: E402
from systems.pendulum import pendulum_wall  # noqa: E402

t = dynamicsymbols._t
RNG = np.random.default_rng(20261215)


def _double_pendulum(l1=1.0, l2=0.7, m1=1.3, m2=0.8, g=9.81, d=0.5, e=1.0):
    th1, th2 = dynamicsymbols("theta1 theta2")
    x1, y1 = l1 * sp.sin(th1), -l1 * sp.cos(th1)
    x2, y2 = x1 + l2 * sp.sin(th2), y1 - l2 * sp.cos(th2)
    T = (m1 * (x1.diff(t) ** 2 + y1.diff(t) ** 2) + m2 * (x2.diff(t) ** 2 + y2.diff(t) ** 2)) / 2
    V = g * (m1 * y1 + m2 * y2)
    wall = Gap(d - x2, hybrid.Newton(e), "wall", contact_point=(x2, y2))
    return T - V, [th1, th2], lagrangian_system(T - V, [th1, th2], t, constraints=[wall])


def _table(r=0.5, gamma=1.3, omega=2 * np.pi, g=9.81):
    z = dynamicsymbols("z")
    a, w, grav = sp.symbols("a omega g")
    L = z.diff(t) ** 2 / 2 - grav * z
    table = Gap(z - a * sp.sin(w * t), hybrid.Newton(r), "table")
    return lagrangian_system(L, [z], t, constraints=[table], period=2 * np.pi / omega,
                             params={a: gamma * g / omega**2, w: omega, grav: g})


def _states(n, k=5, scale=1.5):
    return [(RNG.uniform(0, 2), RNG.uniform(-scale, scale, n), RNG.uniform(-scale, scale, n))
            for _ in range(k)]


def _close(a, b, tol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), (a, b)


# ----------------------------------------------------------------- hand derivations


def test_double_pendulum_matches_the_hand_derivation():
    _, _, sym = _double_pendulum()
    hand = pendulum_wall(1.0, wall=0.5, lengths=(1.0, 0.7), masses=(1.3, 0.8))
    for tt, q, v in _states(2):
        _close(sym.mass_matrix(tt, q), hand.mass_matrix(tt, q))
        _close(sym.generalized_force(tt, q, v), hand.generalized_force(tt, q, v))
        _close(sym.constraints[0].gradient_value(tt, q), hand.constraints[0].gradient_value(tt, q))
        _close(sym.constraints[0].gap_value(tt, q), hand.constraints[0].gap_value(tt, q))


def _lagranges_method(L, q, states):
    """A and F of sympy's LagrangesMethod, evaluated at `states` by sympy's lambdify."""
    lm = LagrangesMethod(L, q)
    lm.form_lagranges_equations()
    qd = [qi.diff(t) for qi in q]
    args = (t, *q, *qd)
    M = sp.lambdify(args, lm.mass_matrix)
    F = sp.lambdify(args, lm.forcing)
    return [(np.array(M(tt, *qq, *vv), float), np.array(F(tt, *qq, *vv), float).ravel())
            for tt, qq, vv in states]


def test_double_pendulum_matches_lagranges_method():
    L, q, sym = _double_pendulum()
    states = _states(2)
    for (tt, qq, vv), (M, F) in zip(states, _lagranges_method(L, q, states)):
        _close(sym.mass_matrix(tt, qq), M)
        _close(sym.generalized_force(tt, qq, vv), F)


def test_explicit_time_dependence_matches_lagranges_method():
    """A pendulum whose pivot moves as (a sin ωt, b cos ωt): the ∂p/∂t term of F."""
    th = dynamicsymbols("theta")
    x = 0.3 * sp.sin(2 * t) + sp.sin(th)
    y = 0.2 * sp.cos(2 * t) - sp.cos(th)
    L = 1.5 * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2 - 1.5 * 9.81 * y
    sym = lagrangian_system(L, [th], t)
    states = _states(1)
    for (tt, qq, vv), (M, F) in zip(states, _lagranges_method(L, [th], states)):
        _close(sym.mass_matrix(tt, qq), M)
        _close(sym.generalized_force(tt, qq, vv), F)


def test_field_jacobian_matches_differences_of_the_field():
    _, _, sym = _double_pendulum()
    for tt, q, v in _states(2):
        y = np.concatenate((q, v))
        D = sym.field_jacobian(tt, y)
        h = 1e-5
        fd = np.column_stack([(sym.vector_field(tt, y + h * e) - sym.vector_field(tt, y - h * e))
                              / (2 * h) for e in np.eye(4)])
        _close(D, fd, 1e-8)


def test_vibrating_table_matches_the_hand_derivation():
    sym, hand = _table(), bb.vibrating_table(0.5, 1.3)
    c, h = sym.constraints[0], hand.constraints[0]
    for tt, q, v in _states(1):
        _close(c.gap_value(tt, q), h.gap_value(tt, q))
        _close(c.gradient_value(tt, q), h.gradient_value(tt, q))
        _close(c.surface_velocity(tt, q), h.surface_velocity(tt, q))
        _close(c.gamma_value(tt, q, v), h.gamma_value(tt, q, v))


def test_vibrating_table_from_its_lagrangian_gives_the_exact_impacts():
    sym = _table(0.8, 1.2)
    traj = hybrid.simulate(sym, q0=[0.5], v0=[0.0], t_span=(0.0, 20.0))
    first = traj.impacts[0]
    t_ex, wm, wp = bb.exact_table_impacts(0.8, 1.2, 0.0, 0.5, 0.0, len(traj.impacts))
    np.testing.assert_allclose([i.t for i in traj.impacts], t_ex, rtol=0, atol=1e-9)
    np.testing.assert_allclose([i.v_plus[0] for i in traj.impacts], wp, rtol=0, atol=1e-8)
    assert len(traj.impacts) >= 10 and first.v_minus[0] == pytest.approx(wm[0], abs=1e-9)


def _block_from_lagrangian(w=0.4, h=0.25, m=2.0, mu=0.5):
    inertia = m * (w**2 + h**2) / 3  # a uniform block
    x, y, th = dynamicsymbols("x y theta")
    L = m * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2 + inertia * th.diff(t) ** 2 / 2 - m * 9.81 * y
    gaps = []
    for k, (a, b) in enumerate([(-w, -h), (w, -h), (w, h), (-w, h)]):
        px = x + a * sp.cos(th) - b * sp.sin(th)
        py = y + a * sp.sin(th) + b * sp.cos(th)
        gaps.append(Gap(py, hybrid.Newton(0.3), f"corner{k}", hybrid.Coulomb(mu),
                        contact_point=(px, py)))
    return lagrangian_system(L, [x, y, th], t, constraints=gaps)


def test_block_corners_match_the_hand_derivation():
    sym = _block_from_lagrangian()
    hand = rigid_body.block(0.4, 0.25, 2.0, 0.3, 0.5)
    _close(sym.mass_matrix(0.0, np.zeros(3)), hand.mass_matrix(0.0, np.zeros(3)))
    for tt, q, v in _states(3):
        for c, hc in zip(sym.constraints, hand.constraints):
            _close(c.gradient_value(tt, q), hc.gradient_value(tt, q))
            _close(c.tangent_value(tt, q), hc.tangent_value(tt, q))
            _close(c.gamma_value(tt, q, v), hc.gamma_value(tt, q, v))


def test_spatial_tangent_maps_velocity_to_the_tangential_speed():
    """A particle in spherical coordinates above the floor z = 0: |T q̇| = |(ẋ, ẏ)|."""
    r, th, ph = dynamicsymbols("r theta phi")
    p = (r * sp.sin(th) * sp.cos(ph), r * sp.sin(th) * sp.sin(ph), 2.0 + r * sp.cos(th))
    L = sum(pi.diff(t) ** 2 for pi in p) / 2
    sym = lagrangian_system(L, [r, th, ph], t, constraints=[Gap(p[2], contact_point=p)])
    c = sym.constraints[0]
    for tt, q, v in _states(3):
        q = np.abs(q) + 0.2
        T = c.tangent_value(tt, q)
        J = np.array(sp.Matrix(p).jacobian([r, th, ph]).subs(dict(zip([r, th, ph], q))),
                     dtype=float)
        pdot = J @ v
        assert T.shape == (2, 3)
        assert np.linalg.norm(T @ v) == pytest.approx(np.linalg.norm(pdot[:2]), rel=1e-12)
        assert c.gradient_value(tt, q) @ v == pytest.approx(pdot[2], rel=1e-12)


def test_block_on_a_shaken_floor_gets_a_surface_velocity_without_slip():
    """With a contact point, the derived w moves the corner along the normal only."""
    x, y, th = dynamicsymbols("x y theta")
    L = (x.diff(t) ** 2 + y.diff(t) ** 2) / 2 + 0.1 * th.diff(t) ** 2 / 2 - 9.81 * y
    px, py = x + 0.3 * sp.cos(th) + 0.2 * sp.sin(th), y + 0.3 * sp.sin(th) - 0.2 * sp.cos(th)
    s = 0.05 * sp.sin(3 * t)
    sym = lagrangian_system(L, [x, y, th], t, constraints=[Gap(py - s, contact_point=(px, py))])
    c = sym.constraints[0]
    for tt, q, _ in _states(3):
        w = c.surface_velocity(tt, q)
        assert c.gradient_value(tt, q) @ w == pytest.approx(0.15 * np.cos(3 * tt), abs=1e-13)
        assert abs(c.tangent_value(tt, q) @ w) < 1e-13


# ------------------------------------------------------------------- closed forms


def test_forced_damped_oscillator_follows_its_closed_form():
    """m ẍ + c ẋ + k x = F₀ cos Ωt from L = ½mẋ² − ½kx² and Q = −cẋ + F₀ cos Ωt."""
    m, c, k, F0, W = 2.0, 0.6, 8.0, 1.5, 1.3
    x = dynamicsymbols("x")
    sym = lagrangian_system(m * x.diff(t) ** 2 / 2 - k * x**2 / 2, [x], t,
                            forces=[-c * x.diff(t) + F0 * sp.cos(W * t)])
    x0, v0 = 0.4, -0.2
    traj = hybrid.simulate(sym, q0=[x0], v0=[v0], t_span=(0.0, 12.0))
    X = F0 / np.hypot(k - m * W**2, c * W)
    delta = np.arctan2(c * W, k - m * W**2)
    zeta_w, wd = c / (2 * m), np.sqrt(k / m - (c / (2 * m)) ** 2)
    c1 = x0 - X * np.cos(delta)
    c2 = (v0 - X * W * np.sin(delta) + zeta_w * c1) / wd
    ts = np.linspace(0.0, 12.0, 25)
    exact = (np.exp(-zeta_w * ts) * (c1 * np.cos(wd * ts) + c2 * np.sin(wd * ts))
             + X * np.cos(W * ts - delta))
    np.testing.assert_allclose([traj(s)[0][0] for s in ts], exact, rtol=0, atol=1e-9)


def test_cone_pendulum_conserves_energy_through_elastic_impacts():
    sym = cp.cone_pendulum(1.0)
    traj = hybrid.simulate(sym, q0=[1.0, 0.0], v0=[0.0, 1.5], t_span=(0.0, 10.0))
    E = cp.energy(traj.q, traj.v)
    assert len(traj.impacts) >= 5
    assert np.abs(E - E[0]).max() < 1e-8 * abs(E[0])


def test_cone_pendulum_in_the_plane_of_the_axis_is_a_simple_pendulum():
    """φ ≡ 0: the first impact time by quadrature of θ̇ = −√(2g(cos θ − cos θ₀)/l)."""
    from scipy.integrate import quad
    from scipy.optimize import brentq
    e, th0, alpha, c = 0.7, 1.2, np.pi / 4, np.array([0.45, 0.0, -0.55])
    sym = cp.cone_pendulum(e)
    traj = hybrid.simulate(sym, q0=[th0, 0.0], v0=[0.0, 0.0], t_span=(0.0, 2.0))
    first = traj.impacts[0]

    def gap(th):
        x, z = np.sin(th), -np.cos(th)
        return abs(x - c[0]) * np.cos(alpha) + (z - c[2]) * np.sin(alpha)
    th_hit = brentq(gap, 0.2, th0)
    # t = ∫ dθ/|θ̇| from th_hit to th0; the 1/√ singularity at th0 removed by θ = th0 − s²
    t_hit = quad(lambda s: 2 * s / np.sqrt(2 * 9.81 * (np.cos(th0 - s * s) - np.cos(th0))),
                 0.0, np.sqrt(th0 - th_hit), epsabs=1e-14, epsrel=1e-13)[0]
    speed = np.sqrt(2 * 9.81 * (np.cos(th_hit) - np.cos(th0)))
    assert first.t == pytest.approx(t_hit, abs=1e-9)
    np.testing.assert_allclose(first.v_plus, [e * speed, 0.0], atol=1e-9)


# ------------------------------------------------------------------- the public API


def test_table_from_lagrangian_has_the_analytic_period_one_orbit():
    o = bb.period_m_orbit(0.5, 1.3)
    pm = hybrid.PoincareMap(_table(0.5, 1.3), hybrid.ImpactSection(0))
    orb = hybrid.find_periodic_orbit(pm, o.t + 0.01, [o.height], [o.v_plus * 1.01])
    assert (orb.t, orb.v[0]) == pytest.approx((o.t, o.v_plus), abs=1e-9)


def test_table_from_lagrangian_continues_to_the_closed_form_period_doubling():
    r = 0.5
    _, gpd = bb.period_m_stability_interval(r, 1)
    o = bb.period_m_orbit(r, 1.3)
    make = lambda G: hybrid.PoincareMap(_table(r, G), hybrid.ImpactSection(0))  # noqa: E731
    orb = hybrid.find_periodic_orbit(make(1.3), o.t, [o.height], [o.v_plus])
    branch = hybrid.continue_orbit(make, (1.3, 1.7), orb)
    pd = [b for b in branch.bifurcations if b.kind is hybrid.BifurcationKind.PERIOD_DOUBLING]
    assert pd and pd[0].parameter == pytest.approx(gpd, abs=1e-8)


def test_exact_field_jacobian_gives_the_pendulum_map_jacobian():
    _, _, sym = _double_pendulum(1.0, 1.0, 1.0, 1.0, d=0.3, e=0.8)
    pm = hybrid.PoincareMap(sym, hybrid.ImpactSection(0))
    pt = tuple(pm(0.0, [0.0, 0.0], [2.0, 3.0]))
    J_fd = pm.jacobian(*pt, method="fd")
    assert np.abs(pm.jacobian(*pt) - J_fd).max() < 1e-6 * np.abs(J_fd).max()


# ------------------------------------------------------------------- bad input


def _q2():
    return list(dynamicsymbols("a b"))


@pytest.mark.parametrize("build, match", [
    (lambda a, b: lagrangian_system(a.diff(t) ** 4 + b.diff(t) ** 2, [a, b], t),
     r"`L` must be quadratic in the velocities"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 - b**2, [a, b], t),
     r"`L`: the mass matrix A = ∂²L/∂q̇² is singular"),
    (lambda a, b: lagrangian_system(-a.diff(t) ** 2 - b.diff(t) ** 2, [a, b], t),
     r"`L`: the mass matrix .* is not positive definite"),
    (lambda a, b: lagrangian_system(sp.Symbol("m") * (a.diff(t) ** 2 + b.diff(t) ** 2), [a, b],
                                    t), r"`L` contains the symbol\(s\) m without a value"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    forces=[a]), r"`forces` must have one expression per "
     r"coordinate, 2; got 1"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    constraints=[Gap(a + b.diff(t))]),
     r"`constraints\[0\].expr` must not depend on the velocities"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    constraints=[a]), r"`constraints\[0\]` must be a "
     r"hybrid.symbolic.Gap"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, sp.Symbol("b")], t),
     r"`q\[1\]` must be a function of `t`"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2, [a], sp.Symbol("s")),
     r"`q\[0\]` must be a function of `t` alone"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2, [a], t, params={sp.Symbol("k"): "x"}),
     r"`params\[k\]` must be a real number"),
    (lambda a, b: Gap(a, contact_point=(a,)), r"`contact_point` must have 2 \(planar\) or 3"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    constraints=[Gap(a * b, contact_point=(a, 0))]),
     r"`contact_point`: the gradient .* must depend on q only through the contact point"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    constraints=[Gap(a, contact_point=(a, b, 0))]),
     r"`constraints\[0\].contact_point` in 3-D has 2 tangent directions, more than the 2 "
     r"coordinates"),
    (lambda a, b: lagrangian_system(a.diff(t) ** 2 + b.diff(t) ** 2, [a, b], t,
                                    constraints=[Gap(a - t, velocity=[1])]),
     r"`constraints\[0\].velocity` must have 2 components; got 1"),
    (lambda a, b: Gap("a + 1"), r"`expr` must be a sympy expression"),
    (lambda a, b: Gap(a, law=0.5), r"`law` must be an ImpactLaw"),
])
def test_bad_input_is_named(build, match):
    with pytest.raises(ValueError, match=match):
        build(*_q2())


# -------------------------------------------------------------- optional dependency


def test_import_hybrid_and_systems_does_not_import_sympy():
    code = ("import sys, hybrid, systems, pkgutil, importlib\n"
            "for m in pkgutil.iter_modules(systems.__path__):\n"
            "    importlib.import_module('systems.' + m.name)\n"
            "assert 'sympy' not in sys.modules, 'sympy imported'\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_missing_sympy_names_the_extra():
    code = ("import sys; sys.modules['sympy'] = None\n"
            "try:\n    import hybrid.symbolic\nexcept ImportError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    assert 'pip install "hybrid[symbolic]"' in out


def test_guide_lagrangian_example_reproduces_the_hand_written_pendulum(capsys):
    """The example of docs/guide/symbolic.md runs and prints what its comments say."""
    import pathlib
    import re

    page = pathlib.Path(__file__).parents[1] / "docs" / "guide" / "symbolic.md"
    code = next(c for c in re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"),
                                      re.S)
                if "lagrangian_system(" in c)
    scope: dict = {}
    exec(compile(code, str(page), "exec"), scope)
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "Trajectory(t=[0, 10], dim=2, impacts=6, status=COMPLETED)"
    hand = hybrid.simulate(pendulum_wall(0.9, wall=0.5), q0=[0.0, 0.0], v0=[2.0, 3.0],
                           t_span=(0.0, 10.0))
    times = [imp.t for imp in scope["traj"].impacts]
    np.testing.assert_allclose(times, [imp.t for imp in hand.impacts], rtol=0, atol=1e-13)
    assert printed[1].startswith("0.10237188260")


def test_vectorized_evaluation_matches_the_scalar_one():
    """The guards' vectorized samples (q of shape (n, m)) against one state at a time."""
    x, y, th = dynamicsymbols("x y theta")
    L = (x.diff(t) ** 2 + y.diff(t) ** 2) / 2 + 0.1 * th.diff(t) ** 2 / 2 - 9.81 * y
    px, py = x + 0.3 * sp.cos(th) + 0.2 * sp.sin(th), y + 0.3 * sp.sin(th) - 0.2 * sp.cos(th)
    gap = Gap(py - 0.05 * sp.sin(3 * t), contact_point=(px, py))
    c = lagrangian_system(L, [x, y, th], t, constraints=[gap]).constraints[0]
    ts, Q = RNG.uniform(0, 2, 6), RNG.uniform(-1, 1, (3, 6))
    for fun in (c.gap, c.gradient, c.velocity):
        batch = fun(ts, Q)
        single = np.stack([fun(tj, qj) for tj, qj in zip(ts, Q.T)], axis=-1)
        _close(batch, single, 1e-14)


def test_given_surface_velocity_drives_a_box_on_a_belt():
    """A box put at rest on a belt moving at V: ẋ = μ g t until it sticks at t = V/(μ g)."""
    x, y = dynamicsymbols("x y")
    mu, V, g = 0.4, 2.0, 9.81
    belt = Gap(y, hybrid.Newton(0.0), "belt", hybrid.Coulomb(mu), contact_point=(x, y),
               velocity=[V, 0])
    sym = lagrangian_system((x.diff(t) ** 2 + y.diff(t) ** 2) / 2 - g * y, [x, y], t,
                            constraints=[belt])
    traj = hybrid.simulate(sym, q0=[0.0, 0.0], v0=[0.0, 0.0], t_span=(0.0, 1.0))
    speeds = [traj(s)[1][0] for s in (0.2, 0.4, 0.8, 1.0)]
    np.testing.assert_allclose(speeds, [mu * g * 0.2, mu * g * 0.4, V, V], atol=1e-8)


@pytest.mark.parametrize("make, q0, v0", [(lambda: _double_pendulum(e=0.8)[2], [0.2, 0.1],
                                             [1.5, 2.0]), (_table, [0.3], [1.0])],
                         ids=["double-pendulum", "table"])
def test_a_system_from_its_lagrangian_pickles_and_simulates_identically(make, q0, v0):
    """The generated callables pickle as their source (hybrid.sweep sends systems to other
    processes): the copy's run is bitwise the original's, field Jacobian included."""
    import pickle
    system = make()
    copy = pickle.loads(pickle.dumps(system))
    a, b = (hybrid.simulate(s, q0, v0, (0.0, 3.0)) for s in (system, copy))
    assert len(a.impacts) > 0 and np.array_equal(a.impact_times, b.impact_times)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    y = np.concatenate((q0, v0))
    assert np.array_equal(system.field_jacobian(0.4, y), copy.field_jacobian(0.4, y))


# ------------------------------------------------------------------- continuation to grazing
# x'' + x = cos 1.5t with a stop at x = d (Newton(0.8)), from its Lagrangian, continued in d
# from d = 0 with every setting at its default. The 1:1 impacting orbit's flight rises back
# towards the stop in mid-flight and touches it at d_g = −0.26328430735 (the closed form of
# systems.impact_oscillator with ζ = 0). Before: a ContinuationError "stopped at p=17.4…"
# (93.2, 52.2, 0.00125, 375.2, 1538.7 for the ends below) wrapping a ValueError about a start
# point entering the surface, the branch lost, no GRAZING; to d = 1 the last point at 1.0157.

FORCING = 1.5


def _stop(d):
    x = dynamicsymbols("x")
    stop = sp.Symbol("d")
    return lagrangian_system(x.diff(t) ** 2 / 2 - x**2 / 2, [x], t,
                             constraints=[Gap(stop - x, hybrid.Newton(0.8), "stop")],
                             forces=[sp.cos(FORCING * t)], params={stop: d},
                             period=2 * np.pi / FORCING)


def _stop_map(d):
    return hybrid.PoincareMap(_stop(d), hybrid.ImpactSection(0))


@pytest.fixture(scope="module")
def stop_orbit():
    from systems import impact_oscillator as io
    ref = io.period_one_orbit(0.0, 0.8, 0.0, FORCING)
    return hybrid.find_periodic_orbit(_stop_map(0.0), ref.t, [0.0], [ref.v_plus])


def _closed_form_points(branch):
    """Each branch point against the closed-form orbit at its d (1e-9 of the chart's scales);
    the orbits' times in [0, T)."""
    from systems import impact_oscillator as io
    w = branch.chart.scales()
    for d, z, orb in zip(branch.parameters, branch.points, branch.orbits):
        ref = io.period_one_orbit(d, 0.8, 0.0, FORCING)
        assert abs(z[0] - ref.t) / w[0] <= 1e-9 and abs(z[1] - ref.v_plus) / w[1] <= 1e-9
        assert 0.0 <= orb.t < 2 * np.pi / FORCING


@pytest.mark.slow
@pytest.mark.parametrize("end", [-0.25, -0.263, -0.265, -0.27, -0.3, -0.6])
def test_continuation_of_a_stop_from_its_lagrangian_meets_the_mid_flight_grazing(stop_orbit,
                                                                                   end):
    """Towards ends past d_g the branch ends with GRAZING at d_g to the default locate_tol
    (1e-9 of the parameter's scale; measured 2e-11), the orbit's flight touching the stop; to
    ends before it, exactly on the end. The same whatever the end."""
    from systems import impact_oscillator as io
    d_g = io.flight_grazing_stop(0.8, 0.0, FORCING, bracket=(-0.26, -0.27))
    branch = hybrid.continue_orbit(_stop_map, (0.0, end), stop_orbit)
    assert np.all((branch.parameters <= 0.0) & (branch.parameters >= max(end, d_g)))
    _closed_form_points(branch)
    if end > d_g:
        assert branch.bifurcations == [] and branch.parameters[-1] == end
        assert branch.message == f"reached the end of the parameter range, p={end:.12g}."
        return
    assert [b.kind for b in branch.bifurcations] == [hybrid.BifurcationKind.GRAZING]
    graze = branch.bifurcations[0]
    assert abs(graze.parameter - d_g) <= 1e-9 * abs(end)
    assert branch.message.startswith(f"stopped at a grazing at p={graze.parameter:.12g}: the "
                                     "flight touches 'stop' (an interior minimum of its gap "
                                     "vanishes)")
    assert graze.bracket[1] < d_g < graze.bracket[0] == branch.parameters[-1]


@pytest.mark.slow
def test_continuation_of_a_stop_from_its_lagrangian_ends_exactly_on_the_range_end(stop_orbit):
    """To d = 1 (past the free amplitude 0.8: without damping the impacting orbit goes on) the
    last point is at d = 1 exactly and a fixed point of the map there."""
    branch = hybrid.continue_orbit(_stop_map, (0.0, 1.0), stop_orbit)
    assert branch.parameters[-1] == 1.0 and branch.bifurcations == []
    orb = branch.orbits[-1]
    back = _stop_map(1.0)(orb.t, orb.q, orb.v)
    assert back.t == pytest.approx(orb.t, abs=1e-9) and back.v == pytest.approx(orb.v, abs=1e-9)
    assert all(0.0 <= o.t < 2 * np.pi / FORCING for o in branch.orbits)

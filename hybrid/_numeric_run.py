"""The run of :func:`simulate` whose plain numeric flights may run compiled.

:class:`NumericRun` is :func:`~hybrid.simulate`'s run for the default flow when
:func:`eligible` says the compiled numeric flights of :mod:`hybrid._compiled_numeric` may take
its plain stretches (numba installed, ``NumericFlow(method="DOP853" or "RK45")``, one Newton
constraint, a constant mass matrix). It imports numba only when it compiles, after
`COMPILE_AFTER` impacts made in the engine: a shorter run is the engine's own, record for
record, and ``import hybrid`` does not load numba.
"""

from __future__ import annotations

import importlib.util
import math
from typing import Any

import numpy as np

from ._dense import lobatto_nodes, samples_to_coefficients
from ._errors import FlowModelError
from ._exact import _BACK, ExactRun, _EngineLeg, _Stop, gap_floor
from ._flow import NumericFlow
from ._laws import Newton
from ._trajectory import Impact, ImpactKind, Status

__all__ = ["COMPILE_AFTER", "NumericRun", "eligible"]

#: impacts a run makes in the engine before it compiles the kernel (numba: several seconds,
#: once per process and set of callables), unless the kernel is compiled already
COMPILE_AFTER = 10_000
#: the (force, gap, gradient, velocity) functions whose kernel has run in this process
_WARM: set = set()
#: those whose kernel raised in this process (the engine alone from then on)
_BROKEN: set = set()
#: whether numba is installed (looked up without importing it)
_NUMBA = importlib.util.find_spec("numba") is not None


def eligible(system, flow, events) -> bool:
    """Whether a run of `simulate` may use the kernel (before its callables are compiled).

    numba installed, no events, ``NumericFlow(method="DOP853" or "RK45", compiled=True)``
    itself (a subclass may step otherwise) without solver options, a constant mass matrix,
    and one constraint with Newton's law and no tangent rows.
    """
    return (_NUMBA and not events and type(flow) is NumericFlow
            and flow.compiled and flow.method in ("DOP853", "RK45") and not flow.options
            and system.dim is not None and len(system.constraints) == 1
            and type(system.constraints[0].law) is Newton
            and system.constraints[0].tangent is None)


def _key(system) -> tuple:
    c = system.constraints[0]
    return tuple(getattr(fn, "func", fn) for fn in (system.force, c.gap, c.gradient, c.velocity))


class NumericRun(ExactRun):
    """A run of :func:`simulate` with a numeric flow whose plain stretches run compiled.

    The engine makes the first `COMPILE_AFTER` impacts (none when the kernel is compiled for
    these callables already); a run that ends before is the engine's own, record for
    record. After that, plain stretches alternate with engine legs, each handing back after
    a plain impact (:class:`~hybrid._exact._EngineLeg`): after a stretch of fewer than 8
    impacts the next leg makes twice as many before it hands back (at most 1024), so that a
    system the kernel seldom takes runs at the engine's speed.
    """

    def __init__(self, system, flow, options, max_impacts, h, *, dense=True):
        super().__init__(system, flow, options, max_impacts, h, dense=dense)
        self.kernel: Any = None
        self.first: Any = None
        self.chunk = 1024 if max_impacts is None else min(1024, max_impacts)
        n = self.A.shape[0]
        #: the kernel's impacts: t, q, v⁻, v⁺, P_n, ḟ₊, resolution, the flight's last step + 1
        self.buffers = (np.empty(self.chunk), *(np.empty((self.chunk, n)) for _ in range(3)),
                        *(np.empty(self.chunk) for _ in range(3)),
                        np.empty(self.chunk, dtype=np.int64))
        #: the kernel's steps: t_old, h, t, y_old, y, dense coefficients, the next step's size
        cap = 4096
        self.steps = (np.empty(cap), np.empty(cap), np.empty(cap), np.empty((cap, 2 * n)),
                      np.empty((cap, 2 * n)), np.empty((cap, 7, 2 * n)), np.empty(1))

    def run(self, t0, t1, q, v):
        """Simulate from (t0, q, v) to t1; return the Trajectory."""
        after = 0 if _key(self.system) in _WARM else COMPILE_AFTER
        leg = _EngineLeg(self.system, self.flow, self.opt, self.max_impacts, self.h,
                         self.zeno, self.store_dense, after)
        tail = leg.run(t0, t1, q, v)
        if tail.message != _BACK:
            return tail  # the engine's run
        self.first = (leg, tail)
        return super().run(t0, t1, q, v)

    def _legs(self, t, t1, q, v):
        leg, tail = self.first
        self._absorb(tail)
        self.zeno = leg.zeno
        self.h_step = leg.stepper.step_size
        t, q, v, _, sep, floor = self._handed_state()
        self._compile_kernel(t, q, v)
        after = 0
        while True:
            made = 0
            if self.kernel is not None:
                t, q, v, sep, floor, made = self._numeric_flights(t, t1, q, v, sep, floor)
            after = 0 if made >= 8 else min(max(1, 2 * after), 1024)
            t, q, v, _, sep, floor = self._engine_leg(
                t1, after if self.kernel else None, self._restart_step(t, q, v, sep))

    def _engine_leg(self, t1, after=0, first_step=None):
        """As :meth:`ExactRun._engine_leg`; with `after` None the leg never hands back."""
        if after is None:
            after = np.iinfo(np.int64).max
        return super()._engine_leg(t1, after, first_step)

    def _restart_step(self, t, q, v, sep):
        """The engine's first step after the last impact (``Run._first_step``).

        The step that held it, at most an eighth of the predicted flight 2ḟ₊/|f̈|.
        """
        if not self.h_step:
            return None
        c = self.cons[0]
        a_n = float(c.gradient_value(t, q) @ self.system.acceleration(t, q, v)) + c.gamma_value(
            t, q, v, self.time_scale)
        if sep > 0.0 and a_n < 0.0:
            return min(self.h_step, 0.25 * sep / -a_n)
        return self.h_step

    def _compile_kernel(self, t, q, v):
        """The compiled force and constraint (None when either does not compile)."""
        if _key(self.system) in _BROKEN:
            return
        from . import _compiled, _compiled_numeric

        force = _compiled_numeric.compile_force(self.system, t, q, v)
        cc = _compiled.compile_constraint(self.cons[0], t, q)
        self.kernel = None if force is None or cc is None else (*force, cc)

    def _numeric_flights(self, t, t1, q, v, sep, floor):
        """The plain flights from a post-impact state in the kernel, recorded.

        Returns the state after the last of them and the number of impacts made.
        """
        from . import _compiled_numeric as kernel

        force, pf, cc = self.kernel
        zm = self.zeno[0]
        zeno = np.array([math.nan if zm.last_t is None else zm.last_t,
                         math.nan if zm.last_dt is None else zm.last_dt, zm.run,
                         zm.run_speed])
        law = self.cons[0].law
        assert isinstance(law, Newton)  # (eligible's condition)
        h_step = self.h_step if self.h_step else self.h
        made = 0
        while True:
            left = self.chunk if self.max_impacts is None else min(
                self.chunk, self.max_impacts - self.n_impacts)
            settings = (self.A, self.Ainv, float(law.e), self.flow.rtol, self.flow.atol,
                        self.flow.max_step, self.h, t1, left, self.time_scale,
                        self.opt.contact_vtol, self.opt.zeno_impacts, self.opt.zeno_speed_ratio)
            try:
                code, k, ns = kernel.flights(force, pf, cc, self.flow.method,
                                      (t, q, v, h_step, sep, floor), settings, zeno,
                                      self.buffers, self.steps)
            except Exception as err:  # numba's typing of the kernel, or an error raised in it
                if isinstance(err, _numba_error()):  # not compilable: the engine from now on
                    _BROKEN.add(_key(self.system))
                self.kernel = None  # this run: the engine (nothing of the stretch recorded)
                return t, q, v, sep, floor, made
            _WARM.add(_key(self.system))
            if not k:
                return t, q, v, sep, floor, made
            self._record_numeric(t, q, v, k, ns)
            made += k
            T = self.buffers[0][k - 1]
            Q, Vp = self.buffers[1][k - 1].copy(), self.buffers[3][k - 1].copy()
            self._check_force(T, Q, Vp)
            for j in range(k):
                zm.update(self.buffers[0][j], self.buffers[5][j], self.buffers[6][j])
            if self.max_impacts is not None and self.n_impacts >= self.max_impacts:
                raise _Stop(Status.MAX_IMPACTS,
                            f"stopped after max_impacts={self.max_impacts} impacts.")
            t, q, v, sep = float(T), Q, Vp, float(self.buffers[5][k - 1])
            floor = _gap_floor_after(self.cons[0], t, q)
            h_step = float(self.steps[6][0])
            self.h_step = h_step
            if code != kernel.MAX_IMPACTS or k < left:
                if code != kernel.FULL:
                    return t, q, v, sep, floor, made

    def _check_force(self, T, Q, V):
        """The compiled force against the system's at the last impact of a stretch."""
        force, pf, _ = self.kernel
        F = np.asarray(force(T, Q, V, *pf), dtype=float)
        if not np.allclose(F, self.system.generalized_force(T, Q, V), rtol=1e-13, atol=0):
            raise FlowModelError(f"the compiled force differs from the system's at t={T:.17g} "
                                 "(a global variable changed after it was compiled?).")

    def _record_numeric(self, t, q, v, k, ns):
        """The records of k compiled flights (ns steps): impacts, step ends, dense pieces."""
        T, Q, Vm, Vp, Pn = (x[:k].copy() for x in self.buffers[:5])
        last = self.buffers[7][:k]
        name = self.cons[0].name
        impulse = (Vp - Vm) @ self.A.T
        self.impacts.extend(Impact(t_j, Q[j], Vm[j], Vp[j], 0, name, ImpactKind.IMPACT,
                                   impulse[j], p_j, None, None)
                            for j, (t_j, p_j) in enumerate(zip(T.tolist(), Pn.tolist())))
        self.n_impacts += k
        a, h, b, y0, y1, C = (x[:ns].copy() for x in self.steps[:6])
        n = self.A.shape[0]
        if self.store_dense:
            self._flush_flights()
            end = b.copy()
            end[last - 1] = T  # the last step of each flight ends at its impact
            nodes = lobatto_nodes(self.flow.dense_degree + 1)
            from . import _compiled_numeric as kernel

            values = kernel._dense_nodes(kernel.tableau(self.flow.method)[0], nodes, y0, h,
                                         C)
            values[:, -1] = y1
            self.pieces.append({"dense_a": a.copy(), "dense_b": b.copy(), "dense_end": end,
                                "dense_c": samples_to_coefficients(values)})
            # rows: each step's end but the flight's last, then both sides of its impact
            order_t: list = []
            order_y: list = []
            start = 0
            for j in range(k):
                stop = int(last[j])
                order_t.extend(b[start:stop - 1].tolist())
                order_y.extend(y1[start:stop - 1])
                order_t.extend((float(T[j]), float(T[j])))
                order_y.extend((np.concatenate((Q[j], Vm[j])), np.concatenate((Q[j], Vp[j]))))
                start = stop
            self.rec_t.extend(order_t)
            self.rec_y.extend(order_y)
        else:
            self.rec_t.extend(np.repeat(T, 2).tolist())
            Y = np.empty((k, 2, 2 * n))
            Y[:, :, :n] = Q[:, None]
            Y[:, 0, n:], Y[:, 1, n:] = Vm, Vp
            self.rec_y.extend(Y.reshape(2 * k, 2 * n))


def _numba_error() -> type:
    """Numba's base class of its compilation errors."""
    from numba.core.errors import NumbaError

    return NumbaError


def _gap_floor_after(c, t, q) -> float:
    return gap_floor(0.0, c.gradient_value(t, q), c.surface_velocity(t, q), t, q)

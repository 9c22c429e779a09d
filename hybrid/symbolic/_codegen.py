"""Flat numeric code from sympy expressions: common subexpressions, then straight-line Python.

:func:`compile_function` builds, from a few arrays of expressions in the internal symbols
(``_t``, ``_q0`` ..., ``_u0`` ...), one Python function whose body is the common-subexpression
elimination (``sympy.cse``) of all of them, printed as straight-line code — what ``lambdify``
with ``cse=True`` does, with two bodies in one function: a scalar one (``math`` functions on
Python floats, the fast path for one state) and, when asked, a vectorized one (``numpy``
functions; q of shape (n, m) returns shape ``shape + (m,)``, constant entries broadcast).
Floats are printed with ``repr`` so that every parameter value is kept to the last bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["compile_function"]


class _MathPrinter(PythonCodePrinter):
    def _print_Float(self, expr):
        return repr(float(expr))


class _NumpyPrinter(NumPyPrinter):
    def _print_Float(self, expr):
        return repr(float(expr))


def _body(exprs: list, shapes: Sequence[tuple], printer, vectorized: bool) -> list[str]:
    """Lines computing every output into ``_out<k>`` and returning them."""
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    lines = [f"{printer.doprint(s)} = {printer.doprint(e)}" for s, e in subs]
    pos = 0
    names = []
    for k, shape in enumerate(shapes):
        size = math.prod(shape)
        outs = reduced[pos:pos + size]
        pos += size
        name = f"_out{k}"
        names.append(name)
        if not vectorized and shape == ():
            lines.append(f"{name} = float({printer.doprint(outs[0])})")
            continue
        batch = " + _batch" if vectorized else ""
        lines.append(f"{name} = numpy.empty({shape!r}{batch})")
        for idx, e in zip(np.ndindex(*shape), outs):
            target = f"{name}[{', '.join(map(str, idx))}]" if idx else f"{name}[...]"
            lines.append(f"{target} = {printer.doprint(e)}")
    lines.append(f"return ({', '.join(names)},)" if len(names) > 1 else f"return {names[0]}")
    return lines


def compile_function(name: str, args: Sequence[tuple[str, Sequence[sp.Symbol]]],
                     outputs: Sequence[sp.Array | sp.Expr], *, vectorized: bool = False):
    """A Python function ``name(*args)`` evaluating `outputs`, flat code after cse.

    Parameters
    ----------
    name : str
        The function's name (for tracebacks).
    args : sequence of (str, sequence of Symbol)
        Each argument's name and the symbols it carries: a scalar (one symbol, e.g. ``t``)
        or an array whose entries are the symbols (``q``: ``q[0]``, ...).
    outputs : sequence of sympy expressions or arrays
        What the function returns: a float for a scalar expression, an ndarray of the
        array's shape otherwise (a tuple when there are several outputs).
    vectorized : bool
        Also accept array arguments (t of shape (m,), q of shape (n, m)) and return the
        shapes with a trailing (m,).

    Returns
    -------
    callable
    """
    flat: list = []
    shapes: list[tuple] = []
    for out in outputs:
        arr = sp.Array(out) if isinstance(out, (sp.MatrixBase, list, tuple)) else out
        if isinstance(arr, sp.NDimArray):
            shapes.append(tuple(arr.shape))
            flat.extend(sp.flatten(arr.tolist()) if arr.shape else [arr[()]])
        else:
            shapes.append(())
            flat.append(sp.sympify(arr))
    params = ", ".join(a for a, _ in args)
    src = [f"def {name}({params}):"]
    unpack_scalar, unpack_vector = [], []
    for arg, syms in args:
        if len(syms) == 1 and arg == "t":
            unpack_scalar.append(f"{syms[0]} = float({arg})")
            unpack_vector.append(f"{syms[0]} = {arg}")
            continue
        targets = ", ".join(str(s) for s in syms) + ("," if len(syms) == 1 else "")
        unpack_scalar.append(f"{targets} = numpy.asarray({arg}, dtype=float).tolist()")
        unpack_vector.append(f"{targets} = numpy.asarray({arg}, dtype=float)")
    scalar = unpack_scalar + _body(flat, shapes, _MathPrinter(), vectorized=False)
    if vectorized:
        first = next(a for a, syms in args if a != "t")
        src.append(f"    if numpy.ndim({first}) == 1:")
        src += [f"        {line}" for line in scalar]
        src.append(f"    _batch = numpy.shape({first})[1:]")
        src += [f"    {line}" for line in unpack_vector
                + _body(flat, shapes, _NumpyPrinter(), vectorized=True)]
    else:
        src += [f"    {line}" for line in scalar]
    return GeneratedFunction(name, "\n".join(src))


class GeneratedFunction:
    """A function compiled from generated source: callable, and pickled as its source.

    A function made by ``exec`` cannot be pickled by reference (it lives in no module), so a
    system built by :mod:`hybrid.symbolic` could not be sent to another process
    (:func:`hybrid.sweep`); this wrapper pickles the source and compiles it again on loading.

    Parameters
    ----------
    name : str
        The function's name in `source`.
    source : str
        Python source defining it (using ``math`` and ``numpy``).
    """

    __slots__ = ("_fun", "name", "source")

    def __init__(self, name: str, source: str):
        self.name, self.source = name, source
        namespace: dict[str, Any] = {"math": math, "numpy": np}
        exec(compile(source, f"<hybrid.symbolic {name}>", "exec"), namespace)  # noqa: S102
        self._fun = namespace[name]

    def __call__(self, *args):
        """Evaluate the generated function."""
        return self._fun(*args)

    def __reduce__(self):
        """Pickle as (name, source)."""
        return GeneratedFunction, (self.name, self.source)

    def __repr__(self) -> str:
        return f"<hybrid.symbolic generated function {self.name}>"

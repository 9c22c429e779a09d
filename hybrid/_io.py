"""Versioned ``.npz`` persistence of a :class:`~hybrid.Trajectory` (no pickling).

Format versions
---------------
1
    The samples ``t, q, v``; the impacts ``impact_t, impact_q, impact_v_minus, impact_v_plus,
    impact_constraint, impact_name, impact_kind``; the event records ``event_t, event_q,
    event_v, event_index, event_name``; ``status``, ``message``; the dense output
    ``dense_a, dense_b, dense_end, dense_c``. No ``format_version`` key.
2
    Version 1 plus ``format_version`` (= 2), ``n_constraints`` (m), the contacts
    ``contact_constraint, contact_name, contact_t_start, contact_t_end, contact_ended_by,
    contact_entered_by, contact_slip_count`` with their slip intervals concatenated in
    ``slip_t_start, slip_t_end, slip_state``, and the contact forces
    ``force_a, force_b, force_end, force_c`` (a piecewise Chebyshev output of dimension m).
3
    Version 2 (with ``format_version`` = 3) plus the impulse of every impact record:
    ``impact_impulse`` (p, n), ``impact_impulse_normal`` (p,), ``impact_impulse_known`` (p,)
    (1 when the record has an impulse, 0 for one loaded from an older file: its impulse
    entries are zeros), ``impact_impulse_tangent`` (p, k_max) with ``impact_tangent_dim``
    (p,) (k of each record, 0 when it has no tangential components; the rows are padded with
    zeros) and ``impact_regime`` (p,) (the ImpactRegime value, "" for None). Version-2 files
    load with impulses and regimes None.
4
    Version 3 (with ``format_version`` = 4) plus ``dense_stored`` (1, or 0 for a run
    simulated with ``dense=False``: then the ``dense_*`` and ``force_*`` pieces are empty and
    the loaded trajectory has no dense output either). Older files load as dense.

:func:`load_trajectory` reads every version up to :data:`FORMAT_VERSION` and validates what it
reads: anything it cannot use raises one :class:`ValueError` that names the file (a missing
file: :class:`FileNotFoundError`, as :func:`numpy.load`). It takes the name
:func:`save_trajectory` was given: ``.npz`` is appended to a name without it, as the writer
does, when no file has the name itself.
"""

from __future__ import annotations

import errno
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ._dense import PiecewiseChebyshev
from ._events import EventRecord
from ._trajectory import (
    Contact,
    ContactEnd,
    ContactStart,
    Impact,
    ImpactKind,
    ImpactRegime,
    SlipInterval,
    SlipState,
    Status,
    Trajectory,
)

__all__ = ["FORMAT_VERSION", "load_trajectory", "save_trajectory"]

#: the version :func:`save_trajectory` writes
FORMAT_VERSION = 4

# key -> (dtype kind, ndim) per format version; "f" float, "i" integer, "U" text
_V1 = {
    "t": ("f", 1), "q": ("f", 2), "v": ("f", 2),
    "impact_t": ("f", 1), "impact_q": ("f", 2), "impact_v_minus": ("f", 2),
    "impact_v_plus": ("f", 2), "impact_constraint": ("i", 1), "impact_name": ("U", 1),
    "impact_kind": ("U", 1),
    "event_t": ("f", 1), "event_q": ("f", 2), "event_v": ("f", 2), "event_index": ("i", 1),
    "event_name": ("U", 1),
    "status": ("U", 0), "message": ("U", 0),
    "dense_a": ("f", 1), "dense_b": ("f", 1), "dense_end": ("f", 1), "dense_c": ("f", 3),
}
_V2 = {
    **_V1,
    "format_version": ("i", 0), "n_constraints": ("i", 0),
    "contact_constraint": ("i", 1), "contact_name": ("U", 1), "contact_t_start": ("f", 1),
    "contact_t_end": ("f", 1), "contact_ended_by": ("U", 1), "contact_entered_by": ("U", 1),
    "contact_slip_count": ("i", 1),
    "slip_t_start": ("f", 1), "slip_t_end": ("f", 1), "slip_state": ("U", 1),
    "force_a": ("f", 1), "force_b": ("f", 1), "force_end": ("f", 1), "force_c": ("f", 3),
}
_V3 = {
    **_V2,
    "impact_impulse": ("f", 2), "impact_impulse_normal": ("f", 1),
    "impact_impulse_known": ("i", 1), "impact_impulse_tangent": ("f", 2),
    "impact_tangent_dim": ("i", 1), "impact_regime": ("U", 1),
}
_V4 = {**_V3, "dense_stored": ("i", 0)}
_KEYS = {1: _V1, 2: _V2, 3: _V3, 4: _V4}


class _Unusable(Exception):
    """Internal: the reason a file cannot be used (re-raised as a ValueError naming it)."""


# ------------------------------------------------------------------------------------ save
def _fspath(path, verb: str) -> str:
    try:
        return os.fspath(path)
    except TypeError:
        raise ValueError(f"`path` must be a str or path-like to {verb}; got "
                         f"{type(path).__name__}.") from None


def save_trajectory(traj: Trajectory, path) -> Path:
    """Write `traj` to a ``.npz`` file of format :data:`FORMAT_VERSION`; return its path.

    Parameters
    ----------
    traj : Trajectory
    path : str or path-like
        ``.npz`` is appended when the name lacks that suffix (as numpy does).

    Returns
    -------
    Path
    """
    if not isinstance(traj, Trajectory):
        raise ValueError(f"`traj` must be a hybrid.Trajectory; got {type(traj).__name__}.")
    path = Path(_fspath(path, "save to"))
    n = traj.dim
    imp, evs, cons = traj.impacts, traj.events, traj.contacts
    m = traj.n_constraints
    stored = traj.has_dense
    force = traj._force if traj._force is not None and stored else PiecewiseChebyshev(
        0 if m is None else m)
    dense = traj._dense if traj._dense is not None else PiecewiseChebyshev(2 * n)
    slips = [s for c in cons for s in c.slip]
    pieces: dict[str, Any] = {**dense.to_arrays("dense"), **force.to_arrays("force"),
                              **_impulse_arrays(imp, n)}
    np.savez_compressed(
        path, format_version=np.array(FORMAT_VERSION),
        dense_stored=np.array(int(stored), dtype=np.int64),
        t=traj.t, q=traj.q, v=traj.v,
        impact_t=np.array([i.t for i in imp], dtype=float),
        impact_q=np.array([i.q for i in imp], dtype=float).reshape(-1, n),
        impact_v_minus=np.array([i.v_minus for i in imp], dtype=float).reshape(-1, n),
        impact_v_plus=np.array([i.v_plus for i in imp], dtype=float).reshape(-1, n),
        impact_constraint=np.array([i.constraint for i in imp], dtype=np.int64),
        impact_name=np.array([i.name for i in imp], dtype=str),
        impact_kind=np.array([i.kind.value for i in imp], dtype=str),
        event_t=np.array([r.t for r in evs], dtype=float),
        event_q=np.array([r.q for r in evs], dtype=float).reshape(-1, n),
        event_v=np.array([r.v for r in evs], dtype=float).reshape(-1, n),
        event_index=np.array([r.event for r in evs], dtype=np.int64),
        event_name=np.array([r.name for r in evs], dtype=str),
        status=np.array(traj.status.value), message=np.array(traj.message),
        # -1: unknown (a trajectory loaded from a version-1 file)
        n_constraints=np.array(-1 if m is None else m, dtype=np.int64),
        contact_constraint=np.array([c.constraint for c in cons], dtype=np.int64),
        contact_name=np.array([c.name for c in cons], dtype=str),
        contact_t_start=np.array([c.t_start for c in cons], dtype=float),
        contact_t_end=np.array([c.t_end for c in cons], dtype=float),
        contact_ended_by=np.array([c.ended_by.value for c in cons], dtype=str),
        contact_entered_by=np.array([c.entered_by.value for c in cons], dtype=str),
        contact_slip_count=np.array([len(c.slip) for c in cons], dtype=np.int64),
        slip_t_start=np.array([s.t_start for s in slips], dtype=float),
        slip_t_end=np.array([s.t_end for s in slips], dtype=float),
        slip_state=np.array([s.state.value for s in slips], dtype=str),
        **pieces,
    )
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def _impulse_arrays(imp, n: int) -> dict[str, np.ndarray]:
    """The version-3 impulse keys of the impact records `imp` (absent entries as zeros)."""
    dims = [0 if i.impulse_tangent is None else len(i.impulse_tangent) for i in imp]
    k_max = max(dims, default=0)
    tangent = np.zeros((len(imp), k_max))
    for row, (i, k) in enumerate(zip(imp, dims)):
        if k:
            tangent[row, :k] = i.impulse_tangent
    known = [i.impulse is not None and i.impulse_normal is not None for i in imp]
    return {
        "impact_impulse": np.array([i.impulse if ok else np.zeros(n)
                                    for i, ok in zip(imp, known)], dtype=float).reshape(-1, n),
        "impact_impulse_normal": np.array([i.impulse_normal if ok else 0.0
                                           for i, ok in zip(imp, known)], dtype=float),
        "impact_impulse_known": np.array(known, dtype=np.int64),
        "impact_impulse_tangent": tangent,
        "impact_tangent_dim": np.array(dims, dtype=np.int64),
        "impact_regime": np.array(["" if i.regime is None else i.regime.value for i in imp],
                                  dtype=str).reshape(-1),
    }


# ------------------------------------------------------------------------------------ load
def load_trajectory(path) -> Trajectory:
    """Read and validate a file written by :func:`save_trajectory` (any version ≤ 4).

    Parameters
    ----------
    path : str or path-like
        The file, or the name it was saved under: ``.npz`` is appended when `path` does not
        end with it and is not a file, but the name with ``.npz`` is (as :func:`numpy.savez`
        and :func:`save_trajectory` append it).

    Returns
    -------
    Trajectory

    Raises
    ------
    FileNotFoundError
        If there is no such file (nor one with ``.npz`` appended).
    ValueError
        Naming the file, for anything that cannot be used (see :meth:`Trajectory.load`).
    """
    name = _resolved(os.fsdecode(_fspath(path, "load from")))
    try:
        data = _read(name)
        return _build(data)
    except _Unusable as err:
        raise ValueError(f"cannot load a trajectory from {name!r}: {err}") from err.__cause__


def _resolved(name: str) -> str:
    """`name`, or the file :func:`save_trajectory` wrote for it: `name` + ``.npz``.

    Raises FileNotFoundError when neither exists (a directory is left to :func:`_read`).
    """
    if not os.path.isfile(name) and not name.endswith(".npz") and os.path.isfile(name + ".npz"):
        return name + ".npz"
    if not os.path.exists(name):
        tried = "" if name.endswith(".npz") else f" (nor {name + '.npz'!r})"
        raise FileNotFoundError(errno.ENOENT, f"cannot load a trajectory: no such file{tried}",
                                name)
    return name


def _read(name: str) -> dict[str, np.ndarray]:
    """Every member of the archive, read eagerly (so that corrupt members fail here)."""
    if os.path.isdir(name):
        raise _Unusable("it is a directory, not a .npz file written by Trajectory.save.")
    try:
        loaded = np.load(name, allow_pickle=False)
    except Exception as err:  # any failure to parse the bytes: the file is unusable
        raise _Unusable(f"not a .npz file written by Trajectory.save ({type(err).__name__}: "
                        f"{err}).") from err
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise _Unusable("not a .npz archive (a single .npy array or other data), so not a "
                        "file written by Trajectory.save.")
    out, key = {}, None
    try:
        with loaded as archive:
            for key in archive.files:
                out[key] = archive[key]
    except Exception as err:  # truncated or corrupt members: CRC, zlib, EOF, header errors
        where = f" (member {key!r})" if key is not None else ""
        raise _Unusable(f"the archive is corrupt, truncated or holds pickled data{where}: "
                        f"{type(err).__name__}: {err}") from err
    for key, value in out.items():
        if not isinstance(value, np.ndarray):  # numpy gives a member not named *.npy as bytes
            raise _Unusable(f"its member {key!r} is not a .npy array ({len(value)} bytes of "
                            "other data), so it is not a trajectory file written by "
                            "Trajectory.save.")
    return out


def _version(data) -> int:
    if "format_version" not in data:
        later = sorted(set(data) & (set(_V4) - set(_V1)))
        if later:
            raise _Unusable(f"it has no `format_version` (version 1) but holds key(s) of a "
                            f"later version {later[:4]}; the file was altered.")
        return 1
    raw = data["format_version"]
    if raw.dtype.kind not in "iu" or raw.shape != ():
        raise _Unusable(f"`format_version` must be an integer scalar; got dtype {raw.dtype}, "
                        f"shape {raw.shape}.")
    version = int(raw)
    if version > FORMAT_VERSION:
        raise _Unusable(f"it has format version {version}, newer than this library reads "
                        f"(up to {FORMAT_VERSION}); upgrade hybrid to read it.")
    if version < 2:
        raise _Unusable(f"`format_version` must be 2 or more when present; got {version}.")
    return version


def _checked(data, version) -> dict[str, np.ndarray]:
    """The keys of `version`, with dtype kind, dimension and finiteness checked."""
    spec = _KEYS[version]
    missing = [k for k in spec if k not in data]
    if missing:
        if "dense_c" not in data and "t" not in data:
            raise _Unusable(f"not a file written by Trajectory.save (it holds "
                            f"{sorted(data)[:8]}; missing {missing[:8]}).")
        raise _Unusable(f"missing key(s) {missing} of format version {version}.")
    out = {}
    for key, (kind, ndim) in spec.items():
        arr = data[key]
        ok_kind = arr.dtype.kind in ("iu" if kind == "i" else kind)
        if not ok_kind or arr.ndim != ndim:
            want = {"f": "float", "i": "integer", "U": "text"}[kind]
            raise _Unusable(f"`{key}` must be a {want} array with {ndim} dimension(s); got "
                            f"dtype {arr.dtype}, shape {arr.shape}.")
        if kind == "f" and not np.all(np.isfinite(arr)):
            raise _Unusable(f"`{key}` holds non-finite values.")
        out[key] = arr
    return out


def _expect(cond: bool, message: str) -> None:
    if not cond:
        raise _Unusable(message)


def _enum(enum_type, value: str, key: str):
    try:
        return enum_type(str(value))
    except ValueError:
        raise _Unusable(f"`{key}` holds {str(value)!r}, not one of "
                        f"{[e.value for e in enum_type]}.") from None


def _rows(d, keys, n: int) -> int:
    """Common length of the record arrays `keys`; vectors of shape (p, n) checked."""
    p = d[keys[0]].shape[0]
    for key in keys:
        arr = d[key]
        _expect(arr.shape[0] == p, f"`{key}` has {arr.shape[0]} rows, but `{keys[0]}` has {p}.")
        if arr.ndim == 2:
            _expect(arr.shape[1] == n, f"`{key}` must have shape ({p}, {n}); got {arr.shape}.")
    return p


def _dense(d, prefix: str, what: str) -> PiecewiseChebyshev:
    try:
        return PiecewiseChebyshev.from_arrays(d[f"{prefix}_a"], d[f"{prefix}_b"],
                                              d[f"{prefix}_end"], d[f"{prefix}_c"])
    except ValueError as err:
        raise _Unusable(f"inconsistent {what} ({prefix}_*): {err}") from None


def _build(data) -> Trajectory:
    version = _version(data)
    d = _checked(data, version)
    t, q, v = d["t"], d["q"], d["v"]
    _expect(t.shape[0] >= 1, "`t` is empty.")
    n = q.shape[1]
    _expect(n >= 1 and q.shape == v.shape == (t.shape[0], n),
            f"`q` and `v` must have shape ({t.shape[0]}, n) with n >= 1, like `t`; got "
            f"{q.shape} and {v.shape}.")
    _expect(bool(np.all(np.diff(t) >= 0.0)), "`t` is not in increasing order.")
    lo, hi = float(t[0]), float(t[-1])
    status = _enum(Status, str(d["status"]), "status")
    message = str(d["message"])

    # --- dense output: contiguous pieces covering [t[0], t[-1]], of dimension 2n
    has_dense = True
    if version >= 4:
        flag = int(d["dense_stored"])
        _expect(flag in (0, 1), f"`dense_stored` must be 0 or 1; got {flag}.")
        has_dense = flag == 1
    pieces = _dense(d, "dense", "dense output")
    a, _, e, C = pieces._arrays()
    _expect(C.shape[2] == 2 * n, f"`dense_c` must have last dimension 2n = {2 * n}; got "
                                 f"{C.shape[2]}.")
    dense = pieces if has_dense else None
    if not has_dense:
        _expect(a.size == 0, "`dense_stored` is 0 but the file holds dense-output pieces.")
    elif a.size:
        _expect(a[0] == lo and e[-1] == hi and bool(np.all(a[1:] == e[:-1])),
                f"the dense output must cover [{lo!r}, {hi!r}] with contiguous pieces; its "
                f"pieces start at {a[0]!r} and end at {e[-1]!r}.")
    else:
        _expect(lo == hi, "the dense output is empty but the record spans "
                          f"[{lo!r}, {hi!r}].")

    # --- constraints
    if version >= 2:
        stored = int(d["n_constraints"])
        _expect(stored >= -1, f"`n_constraints` must be >= 0 (or -1: unknown); got {stored}.")
        m: int | None = None if stored == -1 else stored
    else:
        m = None

    # --- impacts
    keys = ["impact_t", "impact_q", "impact_v_minus", "impact_v_plus", "impact_constraint",
            "impact_name", "impact_kind"]
    _rows(d, keys, n)
    _within(d["impact_t"], lo, hi, "impact_t")
    _indices(d["impact_constraint"], m, "impact_constraint")
    impacts = [Impact(float(ti), qi, vm, vp, int(c), str(nm), _enum(ImpactKind, k, "impact_kind"))
               for ti, qi, vm, vp, c, nm, k in zip(*(d[key] for key in keys))]
    if version >= 3:
        impacts = _with_impulses(d, impacts, n)

    # --- event records
    keys = ["event_t", "event_q", "event_v", "event_index", "event_name"]
    _rows(d, keys, n)
    _within(d["event_t"], lo, hi, "event_t")
    _indices(d["event_index"], None, "event_index")
    events = [EventRecord(float(ti), qi, vi, int(k), str(nm))
              for ti, qi, vi, k, nm in zip(*(d[key] for key in keys))]

    if version == 1:
        return Trajectory(t, q, v, impacts, status, message, dense, events=events)

    # --- contacts and their slip intervals
    keys = ["contact_constraint", "contact_name", "contact_t_start", "contact_t_end",
            "contact_ended_by", "contact_entered_by", "contact_slip_count"]
    _rows(d, keys, n)
    counts = d["contact_slip_count"]
    _expect(bool(np.all(counts >= 0)), "`contact_slip_count` holds negative counts.")
    _rows(d, ["slip_t_start", "slip_t_end", "slip_state"], n)
    _expect(int(counts.sum()) == d["slip_t_start"].shape[0],
            f"`contact_slip_count` adds up to {int(counts.sum())}, but there are "
            f"{d['slip_t_start'].shape[0]} slip intervals.")
    for key in ("contact_t_start", "contact_t_end", "slip_t_start", "slip_t_end"):
        _within(d[key], lo, hi, key)
    _indices(d["contact_constraint"], m, "contact_constraint")
    slips = [SlipInterval(float(s0), float(s1), _enum(SlipState, st, "slip_state"))
             for s0, s1, st in zip(d["slip_t_start"], d["slip_t_end"], d["slip_state"])]
    contacts, first = [], 0
    for c, nm, t0, t1, end, start, count in zip(*(d[key] for key in keys)):
        try:
            contacts.append(Contact(int(c), str(nm), float(t0), float(t1),
                                    _enum(ContactEnd, end, "contact_ended_by"),
                                    _enum(ContactStart, start, "contact_entered_by"),
                                    tuple(slips[first:first + int(count)])))
        except ValueError as err:
            raise _Unusable(f"contact {len(contacts)}: {err}") from None
        first += int(count)

    # --- contact forces: dimension m, pieces inside the record span
    force = _dense(d, "force", "contact forces")
    fa, _, fe, _ = force._arrays()
    _expect(has_dense or fa.size == 0,
            "`dense_stored` is 0 but the file holds contact-force pieces.")
    if m is None:
        _expect(force.dim == 0 and fa.size == 0 and not contacts,
                "`n_constraints` is unknown (-1) but the file holds contacts or forces.")
        return Trajectory(t, q, v, impacts, status, message, dense, events=events)
    _expect(force.dim == m, f"`force_c` must have last dimension n_constraints = {m}; got "
                            f"{force.dim}.")
    if fa.size:
        _expect(fa[0] >= lo and fe[-1] <= hi,
                f"the contact forces must lie in the record span [{lo!r}, {hi!r}].")
    return Trajectory(t, q, v, impacts, status, message, dense, events=events,
                      contacts=contacts, contact_force=force)


def _with_impulses(d, impacts, n: int) -> list[Impact]:
    """The records with the impulses, contact components and regimes of a version-3 file."""
    keys = ["impact_t", "impact_impulse", "impact_impulse_normal", "impact_impulse_known",
            "impact_impulse_tangent", "impact_tangent_dim", "impact_regime"]
    p = d["impact_t"].shape[0]
    for key in keys[1:]:
        _expect(d[key].shape[0] == p, f"`{key}` has {d[key].shape[0]} rows, but `impact_t` "
                                      f"has {p}.")
    _expect(d["impact_impulse"].shape[1] == n or p == 0,
            f"`impact_impulse` must have shape ({p}, {n}); got {d['impact_impulse'].shape}.")
    dims, tangent = d["impact_tangent_dim"], d["impact_impulse_tangent"]
    _expect(bool(np.all((dims >= 0) & (dims <= tangent.shape[1]))),
            f"`impact_tangent_dim` must lie in [0, {tangent.shape[1]}] (the width of "
            "`impact_impulse_tangent`).")
    _expect(bool(np.all(np.isin(d["impact_impulse_known"], (0, 1)))),
            "`impact_impulse_known` must hold 0 or 1.")
    out = []
    for imp, J, P, known, T, k, reg in zip(impacts, *(d[key] for key in keys[1:])):
        regime = None if str(reg) == "" else _enum(ImpactRegime, reg, "impact_regime")
        out.append(replace(imp, impulse=J if known else None,
                           impulse_normal=float(P) if known else None,
                           impulse_tangent=T[:int(k)].copy() if k else None, regime=regime))
    return out


def _within(times, lo, hi, key) -> None:
    _expect(bool(np.all((times >= lo) & (times <= hi))),
            f"`{key}` holds times outside the record span [{lo!r}, {hi!r}].")


def _indices(idx, m, key) -> None:
    _expect(bool(np.all(idx >= 0)), f"`{key}` holds negative indices.")
    if m is not None and idx.size:
        _expect(int(idx.max()) < m, f"`{key}` holds index {int(idx.max())}, but the system has "
                                    f"{m} constraints.")


"""Versioned .npz persistence: bit-identical round trips, version 1 files, and one clear
ValueError naming the file for anything that cannot be used."""

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

import hybrid
from hybrid import Direction, Event, ImpactEvent, Status, Trajectory, simulate
from hybrid._dense import PiecewiseChebyshev, lobatto_nodes
from systems import bouncing_ball as bb

#: the keys format version 2 added to version 1
V2_ONLY = ("format_version", "n_constraints", "contact_constraint", "contact_name",
           "contact_t_start", "contact_t_end", "contact_ended_by", "contact_entered_by",
           "contact_slip_count", "slip_t_start", "slip_t_end", "slip_state", "force_a",
           "force_b", "force_end", "force_c")
#: the keys format version 3 added to version 2
V3_ONLY = ("impact_impulse", "impact_impulse_normal", "impact_impulse_known",
           "impact_impulse_tangent", "impact_tangent_dim", "impact_regime")
#: the key format version 4 added to version 3
V4_ONLY = ("dense_stored",)


@pytest.fixture(scope="module")
def table_run():
    """A run on the vibrating table with impacts and recorded apex events."""
    apex = Event(lambda t, q, v: v[0], Direction.FALLING, name="apex")
    orb = bb.period_m_orbit(0.5, 1.3)
    return simulate(bb.vibrating_table(0.5, 1.3), [orb.height], [orb.v_plus], (orb.t, 6.0),
                    events=[apex, ImpactEvent(0, terminal=None, name="hits")])


def _with_contacts(traj):
    """`traj` with two synthetic contact phases (one with slip intervals) and their forces
    for a system of m = 2 constraints."""
    t0, t1 = traj.t[0], traj.t[-1]
    a, b, c = t0 + 0.2 * (t1 - t0), t0 + 0.4 * (t1 - t0), t0 + 0.7 * (t1 - t0)
    force = PiecewiseChebyshev(2)
    for lo, hi, k in ((a, b, 0), (c, t1, 1)):
        x = lo + (hi - lo) * lobatto_nodes(9)
        vals = np.zeros((9, 2))
        vals[:, k] = 9.81 + np.sin(x)
        force.append(lo, hi, vals)
    slip = (hybrid.SlipInterval(a, 0.5 * (a + b), hybrid.SlipState.SLIP),
            hybrid.SlipInterval(0.5 * (a + b), b, hybrid.SlipState.STICK))
    contacts = (hybrid.Contact(0, "table", a, b, hybrid.ContactEnd.LIFT_OFF,
                               hybrid.ContactStart.ZENO, slip),
                hybrid.Contact(1, "wall", c, t1, hybrid.ContactEnd.END_OF_RUN,
                               hybrid.ContactStart.DIRECT))
    return Trajectory(traj.t, traj.q, traj.v, traj.impacts, traj.status, traj.message,
                      traj._dense, traj.events, contacts=contacts, contact_force=force)


@pytest.fixture(scope="module")
def saved(table_run, tmp_path_factory):
    traj = _with_contacts(table_run)
    path = traj.save(tmp_path_factory.mktemp("io") / "run.npz")
    return traj, path, Trajectory.load(path)


def _times(traj):
    return np.linspace(traj.t[0], traj.t[-1], 401)


# ------------------------------------------------------------------ round trip
def test_round_trip_dense_output_is_bit_identical(saved):
    traj, _, back = saved
    t = np.concatenate((_times(traj), traj.impact_times, [traj.t[-1]]))
    for a, b in zip(back(t), traj(t)):
        np.testing.assert_array_equal(a, b)


def test_round_trip_contact_force_is_bit_identical(saved):
    traj, _, back = saved
    t = np.concatenate((_times(traj), [c.t_start for c in traj.contacts]))
    np.testing.assert_array_equal(back.contact_force(t), traj.contact_force(t))


def test_round_trip_keeps_the_samples(saved):
    traj, _, back = saved
    for key in ("t", "q", "v"):
        np.testing.assert_array_equal(getattr(back, key), getattr(traj, key))


def test_round_trip_keeps_the_impacts(saved):
    traj, _, back = saved
    assert len(back.impacts) == len(traj.impacts) >= 5
    for a, b in zip(back.impacts, traj.impacts):
        assert (a.t, a.constraint, a.name, a.kind) == (b.t, b.constraint, b.name, b.kind)
        for key in ("q", "v_minus", "v_plus"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_round_trip_keeps_the_events(saved):
    traj, _, back = saved
    assert len(back.events) == len(traj.events) >= 10
    assert {r.name for r in back.events} == {"apex", "hits"}
    for a, b in zip(back.events, traj.events):
        assert (a.t, a.event, a.name) == (b.t, b.event, b.name)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.v, b.v)


def test_round_trip_keeps_the_contacts_and_slip_intervals(saved):
    traj, _, back = saved
    assert back.contacts == traj.contacts and len(back.contacts[0].slip) == 2


def test_round_trip_keeps_status_message_and_constraint_count(saved):
    traj, _, back = saved
    assert (back.status, back.message, back.n_constraints) == (traj.status, traj.message, 2)
    assert repr(back) == repr(traj)


def test_round_trip_of_a_run_without_impacts(tmp_path):
    traj = simulate(bb.fixed_floor(0.7), [1.0], [0.0], (0.0, 0.1))
    back = Trajectory.load(traj.save(tmp_path / "x.npz"))
    assert back.impacts == [] and back.contacts == () and back.success
    assert back(0.05)[0][0] == pytest.approx(1.0 - 0.5 * 9.81 * 0.05**2)


def test_final_impact_state_survives_the_round_trip(tmp_path):
    traj = simulate(bb.fixed_floor(0.5), [1.0], [0.0], (0.0, 10.0), max_impacts=2)
    back = Trajectory.load(traj.save(tmp_path / "end"))
    assert back(back.t[-1])[1][0] == pytest.approx(0.25 * np.sqrt(2 * 9.81), rel=1e-9)


def test_save_appends_the_npz_suffix(tmp_path, table_run):
    assert table_run.save(tmp_path / "run").name == "run.npz"


@pytest.mark.parametrize("name", ["run", "run.v1"])
@pytest.mark.parametrize("kind", [str, Path])
def test_load_takes_the_name_save_was_given(tmp_path, table_run, name, kind, monkeypatch):
    """save("run") writes run.npz (as numpy.savez); load("run") reads it (it said "no such
    file"), from a relative name too."""
    monkeypatch.chdir(tmp_path)
    written = table_run.save(kind(name))
    assert written.name == f"{name}.npz"
    back = Trajectory.load(kind(name))
    np.testing.assert_array_equal(back.t, table_run.t)
    np.testing.assert_array_equal(back.impact_times, table_run.impact_times)


def test_a_file_of_the_name_itself_is_read_first(tmp_path, table_run):
    """`run` exists (not a trajectory): it is the file read, not run.npz beside it."""
    table_run.save(tmp_path / "run")
    (tmp_path / "run").write_text("notes")
    with pytest.raises(ValueError, match=re.escape(repr(str(tmp_path / "run"))) + ": not a .npz"):
        Trajectory.load(tmp_path / "run")


def test_file_records_its_format_version(saved):
    with np.load(saved[1]) as data:
        assert int(data["format_version"]) == 4


# ------------------------------------------------------------------ version 1
def _rewrite(src, dst, drop=(), **replace):
    """Copy the arrays of `src` to `dst`, without the keys `drop`, with `replace` applied."""
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(replace)
    np.savez_compressed(dst, **arrays)
    return dst


@pytest.fixture(scope="module")
def version1(saved, table_run, tmp_path_factory):
    """A file in today's format before versioning: the version-1 keys only."""
    path = table_run.save(tmp_path_factory.mktemp("v1") / "plain.npz")
    return table_run, Trajectory.load(_rewrite(path, path.with_name("v1.npz"),
                                               drop=V2_ONLY + V3_ONLY + V4_ONLY))


def test_version_1_file_loads_with_no_contacts(version1):
    _, back = version1
    assert back.contacts == () and back.n_constraints is None


def test_version_1_file_gives_the_same_dense_output(version1):
    traj, back = version1
    t = _times(traj)
    np.testing.assert_array_equal(back(t)[1], traj(t)[1])


def test_version_1_file_cannot_give_contact_forces(version1):
    with pytest.raises(ValueError, match="does not record the number of constraints"):
        version1[1].contact_force(1.0)


# ------------------------------------------------------------------ unusable files
def _truncated(src, dst):
    dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2])


def _corrupt_member(src, dst):
    """Flip bytes in the middle of the compressed `q` member (the CRC no longer matches)."""
    raw = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as z:
        info = z.getinfo("q.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    mid = start + info.compress_size // 2
    raw[mid:mid + 8] = bytes(b ^ 0xFF for b in raw[mid:mid + 8])
    dst.write_bytes(bytes(raw))


def _zip_with_text(src, dst):
    with zipfile.ZipFile(dst, "w") as z:
        z.writestr("readme.txt", "not a trajectory")


def _zip_with_a_raw_member(src, dst):
    """The members of `src`, with `format_version` stored as text, not as a .npy array."""
    with zipfile.ZipFile(src) as old, zipfile.ZipFile(dst, "w") as new:
        for item in old.infolist():
            if item.filename == "format_version.npy":
                new.writestr("format_version", "4")
            else:
                new.writestr(item, old.read(item))


def _mutate(**replace):
    return lambda src, dst: _rewrite(src, dst, **replace)


def _drop(*keys):
    return lambda src, dst: _rewrite(src, dst, drop=keys)


UNUSABLE = [
    pytest.param(_truncated, "corrupt, truncated|not a .npz", id="truncated"),
    pytest.param(lambda s, d: d.write_bytes(b""), "not a .npz", id="empty"),
    pytest.param(lambda s, d: d.write_text("t,q,v\n0,1,0\n"), "not a .npz", id="text"),
    pytest.param(lambda s, d: d.write_bytes(np.random.default_rng(0).bytes(4096)), "not a .npz",
                 id="random-bytes"),
    pytest.param(_corrupt_member, "corrupt, truncated", id="corrupt-member"),
    pytest.param(lambda s, d: np.savez(d, x=np.arange(3)), "not a file written by Trajectory",
                 id="foreign-npz"),
    pytest.param(lambda s, d: np.save(d, np.arange(3)) or d.with_suffix(".npz.npy").rename(d),
                 "a single .npy array", id="npy-file"),
    pytest.param(_zip_with_text, "its member 'readme.txt' is not a .npy array .*, so it is "
                 "not a trajectory file written by Trajectory.save", id="zip-of-text"),
    pytest.param(_zip_with_a_raw_member, r"its member 'format_version' is not a \.npy array "
                 r"\(1 bytes of other data\), so it is not a trajectory file written by "
                 r"Trajectory\.save\.$", id="member-not-npy"),
    pytest.param(_mutate(q=np.array([None, 1], dtype=object)),
                 r"holds pickled data \(member 'q'\)", id="pickled-member"),
    pytest.param(_drop("dense_c"), r"missing key\(s\) \['dense_c'\]", id="missing-key"),
    pytest.param(_drop("format_version"), "no `format_version` .* but holds key",
                 id="version-key-removed"),
    pytest.param(_drop("n_constraints"), r"missing key\(s\) \['n_constraints'\]",
                 id="v2-key-missing"),
    pytest.param(_mutate(format_version=np.array(5)), "format version 5, newer",
                 id="future-version"),
    pytest.param(_mutate(format_version=np.array(2.0)), "`format_version` must be an integer",
                 id="float-version"),
    pytest.param(_mutate(q=np.zeros((3, 1))), "`q` and `v` must have shape", id="short-q"),
    pytest.param(_mutate(t=np.array(["0", "1"])), "`t` must be a float array", id="text-t"),
    pytest.param(_mutate(impact_t=np.array([np.nan])), "`impact_t` holds non-finite",
                 id="nan-impact-time"),
    pytest.param(_mutate(status=np.array("exploded")), "`status` holds 'exploded'",
                 id="unknown-status"),
    pytest.param(_mutate(impact_kind=np.array(["bounce"])), "`impact_kind`",
                 id="unknown-impact-kind"),
    pytest.param(_mutate(slip_state=np.array(["skid", "stick"])), "`slip_state` holds 'skid'",
                 id="unknown-slip-state"),
    pytest.param(_mutate(contact_slip_count=np.array([3, 0])), "adds up to 3",
                 id="slip-count-inconsistent"),
    pytest.param(_mutate(contact_constraint=np.array([0, 5])), "index 5, but the system has 2",
                 id="contact-index-out-of-range"),
    pytest.param(_mutate(dense_c=np.zeros((2, 3, 4))), "inconsistent dense output|`dense_c`",
                 id="dense-shape"),
    pytest.param(_mutate(dense_end=np.array([0.0])), "inconsistent dense output",
                 id="dense-truncated-pieces"),
    pytest.param(_mutate(force_c=np.zeros((2, 9, 3))), "`force_c` must have last dimension",
                 id="force-dimension"),
]


@pytest.mark.parametrize(("make", "match"), UNUSABLE)
def test_unusable_file_is_one_clear_error_naming_it(saved, tmp_path, make, match):
    dst = tmp_path / "broken-file.npz"
    make(saved[1], dst)
    with pytest.raises(ValueError, match=re.escape(str(dst))) as info:
        Trajectory.load(dst)
    assert re.search(match, str(info.value)), str(info.value)


def test_dense_pieces_with_a_gap_are_rejected(saved, tmp_path):
    with np.load(saved[1]) as data:
        a, end = data["dense_a"].copy(), data["dense_end"].copy()
    a[1] += 1e-3 * (end[1] - a[1])
    dst = _rewrite(saved[1], tmp_path / "gap.npz", dense_a=a)
    with pytest.raises(ValueError, match="contiguous pieces"):
        Trajectory.load(dst)


def test_directory_is_named(tmp_path):
    with pytest.raises(ValueError, match=re.escape(repr(str(tmp_path))) + ": it is a directory"):
        Trajectory.load(tmp_path)


@pytest.mark.parametrize("name, tried", [("missing.npz", ""),
                                         ("missing", r" \(nor '.*missing\.npz'\)")])
def test_missing_file_is_file_not_found(tmp_path, name, tried):
    """As numpy.load: a FileNotFoundError with the file name (a ValueError before)."""
    path = tmp_path / name
    with pytest.raises(FileNotFoundError, match=f"cannot load a trajectory: no such file{tried}"
                                                f": '{re.escape(str(path))}'$") as info:
        Trajectory.load(path)
    assert info.value.filename == str(path)


@pytest.mark.parametrize("path", [None, 3, ["run.npz"]])
def test_path_of_the_wrong_type_is_named(path):
    with pytest.raises(ValueError, match="`path` must be a str or path-like"):
        Trajectory.load(path)


def test_corrupt_file_keeps_the_low_level_cause(saved, tmp_path):
    dst = tmp_path / "cut.npz"
    _truncated(saved[1], dst)
    with pytest.raises(ValueError) as info:
        Trajectory.load(dst)
    assert info.value.__cause__ is not None


def test_saving_to_a_path_of_the_wrong_type_is_named(table_run):
    with pytest.raises(ValueError, match="`path` must be a str or path-like"):
        table_run.save(None)


def test_loaded_status_is_the_enum(saved):
    assert saved[2].status is Status.COMPLETED


# ------------------------------------------------------------------ version 3: impulses
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def coulomb_saved(tmp_path_factory):
    """A rod bouncing on a rough floor (CoulombImpact: slip, stick and reversal regimes)."""
    from systems import rigid_body as rb

    rod = rb.rod(1.0, 1.0, law=hybrid.CoulombImpact(0.55, 0.9, "stronge"))
    traj = simulate(rod, [0.0, 0.5, np.pi / 4], [0.5, 0.0, 0.0], (0.0, 1.0), max_impacts=6)
    path = traj.save(tmp_path_factory.mktemp("v3") / "rod.npz")
    return traj, path, Trajectory.load(path)


def test_round_trip_keeps_impulses_and_regimes(coulomb_saved):
    traj, _, back = coulomb_saved
    assert {imp.regime for imp in traj.impacts} == set(hybrid.ImpactRegime)
    for a, b in zip(back.impacts, traj.impacts):
        assert (a.regime, a.impulse_normal) == (b.regime, b.impulse_normal)
        np.testing.assert_array_equal(a.impulse, b.impulse)
        np.testing.assert_array_equal(a.impulse_tangent, b.impulse_tangent)


def test_round_trip_keeps_absent_tangential_impulses(saved):
    traj, _, back = saved
    assert all(imp.impulse_tangent is None and imp.regime is None for imp in back.impacts)
    for a, b in zip(back.impacts, traj.impacts):
        np.testing.assert_array_equal(a.impulse, b.impulse)


def test_version_2_file_written_by_the_old_code_loads_without_impulses():
    back = Trajectory.load(DATA / "rod_v2.npz")
    assert len(back.impacts) == 3
    assert all(imp.impulse is None and imp.impulse_normal is None and imp.regime is None
               for imp in back.impacts)


def test_version_2_file_keeps_its_newton_impacts():
    """The fixture's impacts are Newton e = 0.5 on the rod's ends: ḟ₊ = −0.5 ḟ₋ at each."""
    back = Trajectory.load(DATA / "rod_v2.npz")
    for imp in back.impacts:
        a = -0.5 if imp.constraint == 0 else 0.5
        grad = np.array([0.0, 1.0, a * np.cos(imp.q[2])])
        assert grad @ imp.v_plus == pytest.approx(-0.5 * (grad @ imp.v_minus), rel=1e-12)


def test_resaved_version_2_file_loads_without_impulses(tmp_path):
    back = Trajectory.load(Trajectory.load(DATA / "rod_v2.npz").save(tmp_path / "again"))
    assert all(imp.impulse is None and imp.regime is None for imp in back.impacts)


def _v3_mutation(key, value):
    def make(src, dst):
        with np.load(src) as data:
            arr = data[key].copy()
        return _rewrite(src, dst, **{key: value(arr)})
    return make


@pytest.mark.parametrize(("make", "match"), [
    pytest.param(_drop("impact_regime"), r"missing key\(s\) \['impact_regime'\]",
                 id="v3-key-missing"),
    pytest.param(_v3_mutation("impact_regime", lambda a: np.full_like(a, "skid")),
                 "`impact_regime` holds 'skid'", id="unknown-regime"),
    pytest.param(_v3_mutation("impact_tangent_dim", lambda a: a + 5),
                 "`impact_tangent_dim` must lie in", id="tangent-dim"),
    pytest.param(_v3_mutation("impact_impulse_known", lambda a: a + 2),
                 "`impact_impulse_known` must hold 0 or 1", id="known-flag"),
    pytest.param(_v3_mutation("impact_impulse_normal", lambda a: a[:-1]),
                 "`impact_impulse_normal` has", id="impulse-rows"),
])
def test_unusable_impulse_records_are_named(coulomb_saved, tmp_path, make, match):
    dst = make(coulomb_saved[1], tmp_path / "broken.npz")
    with pytest.raises(ValueError, match=match):
        Trajectory.load(dst)


# ------------------------------------------------------------------ version 4: dense=False
@pytest.fixture(scope="module")
def sparse_saved(tmp_path_factory):
    """A dense=False run on the table (impacts and a contact phase), saved and loaded."""
    traj = simulate(bb.vibrating_table(0.5, 6.0), [0.05], [2.0], (0.0, 20.0), max_impacts=60,
                    dense=False)
    path = traj.save(tmp_path_factory.mktemp("v4") / "sparse.npz")
    return traj, path, Trajectory.load(path)


def test_dense_false_round_trip_keeps_the_records(sparse_saved):
    traj, _, back = sparse_saved
    assert traj.contacts  # the run has a contact phase, so contacts are round-tripped too
    np.testing.assert_array_equal(back.t, traj.t)
    np.testing.assert_array_equal(back.v, traj.v)
    assert [(i.t, i.kind) for i in back.impacts] == [(i.t, i.kind) for i in traj.impacts]
    assert back.contacts == traj.contacts


def test_dense_false_round_trip_stays_without_dense_output(sparse_saved):
    _, _, back = sparse_saved
    with pytest.raises(ValueError, match="simulated with dense=False"):
        back(back.t[0])


def test_dense_flag_0_with_dense_pieces_is_rejected(tmp_path, saved):
    dst = _rewrite(saved[1], tmp_path / "both.npz", dense_stored=np.array(0))
    with pytest.raises(ValueError, match="`dense_stored` is 0 but the file holds dense"):
        Trajectory.load(dst)


def test_version_3_file_loads_with_its_dense_output(tmp_path, saved):
    traj, path, _ = saved
    v3 = Trajectory.load(_rewrite(path, tmp_path / "v3.npz", drop=V4_ONLY,
                                  format_version=np.array(3)))
    assert v3.has_dense
    np.testing.assert_array_equal(v3(traj.t[1:-1])[0], traj(traj.t[1:-1])[0])

"""The skill library: names, bounds, Algorithm 1's test, save/load; and the task distributions (paper §4.2)."""

import json
import zipfile

import numpy as np
import pytest

from boolrl import FourRooms, Task, base_tasks, solve_evf
from boolrl import LibraryError, SkillLibrary
from boolrl.lifelong import d_best, d_sampled, d_worst, make_distribution


@pytest.fixture(scope="module")
def env():
    return FourRooms()


@pytest.fixture(scope="module")
def library(env):
    lib = SkillLibrary(env)
    for t in base_tasks(40)[:3]:
        lib.add(t, solve_evf(env, t))
    return lib


def test_d_best_starts_with_the_base_tasks_then_samples():
    tasks = d_best(40, seed=1).take(20)
    assert tasks[:6] == base_tasks(40)
    rest = np.stack([t.bits for t in tasks[6:]])
    assert rest.shape == (14, 40) and 0.3 < rest.mean() < 0.7


def test_d_worst_starts_with_every_single_goal_once():
    tasks = d_worst(40, seed=2).take(45)
    singles = tasks[:40]
    assert all(t.bits.sum() == 1 for t in singles)
    assert sorted(int(t.desired()[0]) for t in singles) == list(range(40))
    assert [int(t.desired()[0]) for t in singles] != list(range(40))  # seeded shuffle
    assert all(t.bits.sum() > 1 for t in tasks[40:])


def test_d_sampled_is_uniform_and_seeded():
    a = d_sampled(40, seed=3).take(400)
    b = d_sampled(40, seed=3).take(400)
    c = d_sampled(40, seed=4).take(400)
    assert a == b and a != c
    bits = np.stack([t.bits for t in a])
    # each goal desired with probability 1/2: 16000 Bernoulli draws
    assert abs(bits.mean() - 0.5) < 4 * np.sqrt(0.25 / bits.size)
    assert len(set(a)) == 400  # 2^40 tasks: repeats are (practically) impossible


def test_distribution_iterates_reproducibly_and_names_are_checked():
    d = make_distribution("worst", 40, seed=9)
    assert d.take(42) == d.take(42)
    with pytest.raises(ValueError, match="unknown distribution 'bestest'"):
        make_distribution("bestest", 40)


def test_save_load_round_trips_exactly(env, library, tmp_path):
    path = library.save(tmp_path / "lib.npz")
    loaded = SkillLibrary.load(path, env)
    assert loaded.names == library.names
    assert loaded.tasks == library.tasks
    for name in library.names:
        assert np.array_equal(loaded.evfs[name].values, library.evfs[name].values)
    assert not list(tmp_path.glob("*.tmp"))  # no temporary left behind


def test_save_replaces_atomically_and_an_interrupted_save_keeps_the_old_file(env, library, tmp_path, monkeypatch):
    path = library.save(tmp_path / "lib.npz")
    before = path.read_bytes()

    def crash(*a, **k):
        raise KeyboardInterrupt("power cut")

    monkeypatch.setattr("boolrl.library_file.os.replace", crash)
    bigger = SkillLibrary.load(path, env)
    bigger.add(base_tasks(40)[3], solve_evf(env, base_tasks(40)[3]))
    with pytest.raises(KeyboardInterrupt):
        bigger.save(path)
    assert path.read_bytes() == before
    assert not list(tmp_path.glob("*.tmp"))


def test_truncated_file_is_rejected(env, library, tmp_path):
    path = library.save(tmp_path / "lib.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(LibraryError, match="truncated or corrupt"):
        SkillLibrary.load(path, env)


def _rewrite(path, **replace):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(replace)
    np.savez(path, **arrays)


def test_tampered_values_are_rejected(env, library, tmp_path):
    path = library.save(tmp_path / "lib.npz")
    with np.load(path) as z:
        values = z["values"].copy()
    values[0, 5, 3, 1] += 0.25
    _rewrite(path, values=values)
    with pytest.raises(LibraryError, match="checksum"):
        SkillLibrary.load(path, env)


def test_wrong_world_and_version_are_rejected(env, library, tmp_path):
    path = library.save(tmp_path / "lib.npz")
    with pytest.raises(LibraryError, match="different world"):
        SkillLibrary.load(path, FourRooms(slip_prob=0.1))
    with np.load(path) as z:
        meta = json.loads(bytes(z["meta"]).decode())
    meta["version"] = 99
    _rewrite(path, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    with pytest.raises(LibraryError, match="version 99"):
        SkillLibrary.load(path, env)


def test_not_a_library_and_pickles_are_rejected(env, tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a zip file")
    with pytest.raises(LibraryError, match="corrupt"):
        SkillLibrary.load(junk, env)
    obj = tmp_path / "obj.npz"
    np.savez(obj, values=np.array([{"evil": 1}], dtype=object), bits=np.zeros(1), meta=np.zeros(1))
    with pytest.raises(LibraryError):
        SkillLibrary.load(obj, env)
    with pytest.raises(LibraryError, match="no library file"):
        SkillLibrary.load(tmp_path / "missing.npz", env)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(LibraryError, match="not a boolrl skill library"):
        SkillLibrary.load(other, env)
    assert zipfile.is_zipfile(other)


def test_add_rejects_bad_skills(env, library):
    lib = SkillLibrary(env)
    t = base_tasks(40)[0]
    e = library.evfs["M_a"]
    lib.add(t, e, name="A")
    with pytest.raises(LibraryError, match="already"):
        lib.add(t, e, name="A")
    with pytest.raises(LibraryError, match="identifier"):
        lib.add(t, e, name="__class__")
    with pytest.raises(LibraryError, match="identifier"):
        lib.add(t, e, name="a b")
    with pytest.raises(LibraryError, match="different world"):
        lib.add(t, solve_evf(FourRooms(gamma=0.9), t))
    with pytest.raises(LibraryError, match="40 goals"):
        lib.add(Task([1, 0, 1]), e)
    assert lib.names == ["A"]
    assert lib.covered().sum() == t.bits.sum()


# --- names: the expression language's rule, checked once -------------------------------------------------

@pytest.mark.parametrize("bad", ["true", "false", "True", "False", "not", "and", "or", "lambda", "None", "class",
                                 "a b", "__x", "__class__", "", "1a", "é", "M-1", 3, b"A"])
def test_names_the_expression_language_cannot_use_are_refused_everywhere(env, library, bad):
    t, e = base_tasks(40)[0], library.evfs["M_a"]
    with pytest.raises(LibraryError, match="identifier usable in expressions"):
        SkillLibrary(env).add(t, e, name=bad)
    with pytest.raises(LibraryError, match="identifier usable in expressions"):
        SkillLibrary.from_evfs({bad: e}, env)


def test_every_accepted_name_parses_back_as_that_variable(env, library):
    import boolrl

    lib = SkillLibrary(env)
    for name in ["A", "M_a", "_private", "x1", "Trueish", "nota", "or_"]:
        lib.add(base_tasks(40)[0], library.evfs["M_a"], name=name)
        assert {s.name for s in boolrl.parse(name).free_symbols} == {name}
        assert lib.task_of(name) == base_tasks(40)[0]


# --- one library: bounds, coverage, Algorithm 1's test, composition --------------------------------------

@pytest.fixture(scope="module")
def exact(env):
    """The six exact base tasks, named A..F."""
    bases = base_tasks(40)
    return SkillLibrary.from_evfs({n: solve_evf(env, t) for n, t in zip("ABCDEF", bases)}, env,
                                  dict(zip("ABCDEF", bases)))


def test_bounds_are_the_or_of_the_library_and_match_library_evfs(env, library):
    from boolrl import library_evfs

    bounded, by_function = library.bounded_evfs(), library_evfs(library.evfs)
    upper = np.max(np.stack([e.values for e in library.evfs.values()]), axis=0)
    assert np.array_equal(library.upper(), upper) and not library.upper().flags.writeable
    for name in library.names:
        assert np.array_equal(bounded[name].upper, by_function[name].upper)
        assert np.array_equal(bounded[name].upper, upper) and not bounded[name].lower.any()
    empty = SkillLibrary(env)
    assert empty.bounded_evfs() == {} and not empty.upper().any() and not empty.covered().any()
    assert empty.upper().shape == (env.n_states, env.n_goals, env.model.n_actions)


def test_masked_upper_is_the_planners_evf_on_covered_goals(env, library):
    """Q̄_T(·, g, ·) = r_T(g) · Q̄_MAX(·, g, ·) at every goal the library covers (exact, to 1e-12)."""
    covered = library.covered()
    assert 0 < covered.sum() < 40
    rng = np.random.default_rng(5)
    for _ in range(4):
        task = Task(rng.random(40) < 0.5)
        star = solve_evf(env, task).values
        masked = library.masked(task)
        np.testing.assert_allclose(masked[:, covered], star[:, covered], rtol=0, atol=1e-12)
        assert not masked[:, ~covered].any()


def test_solvable_method_and_function_are_one_code_path(exact, library):
    from boolrl import solvable

    rng = np.random.default_rng(6)
    for lib in (exact, library):
        for _ in range(10):
            task = Task(rng.random(40) < 0.5)
            for test in ("sop", "coverage"):
                a, b = lib.solvable(task, test=test), solvable(task, lib.tasks, test=test)
                assert a == b and a.products == b.products
    with pytest.raises(LibraryError, match="test must be"):
        exact.solvable(Task.empty(40), test="guess")
    assert not SkillLibrary(exact.env).solvable(Task.empty(40), test="coverage").ok  # nothing to mask


def test_compose_by_text_and_by_products_is_the_planners_evf(env, exact):
    rng = np.random.default_rng(7)
    for _ in range(5):
        task = Task(rng.random(40) < 0.5)
        check = exact.solvable(task)
        assert check.ok
        star = solve_evf(env, task).values
        by_text, by_products = exact.compose(check.expression), exact.compose(check.products)
        np.testing.assert_allclose(by_text.values, star, rtol=0, atol=1e-9)
        assert np.array_equal(by_text.values, by_products.values)
        assert exact.task_of(check.expression) == task


def test_first_k_skills(exact):
    two = exact.first(2)
    assert two.names == ["A", "B"] and two.tasks == {n: exact.tasks[n] for n in "AB"}
    assert np.array_equal(two.upper(), np.maximum(exact.evfs["A"].values, exact.evfs["B"].values))
    assert len(exact) == 6  # untouched
    with pytest.raises(LibraryError, match="k must be"):
        exact.first(7)


def test_from_evfs_reads_tasks_off_the_evfs_and_checks_the_world(env, exact):
    lib = SkillLibrary.from_evfs(exact.evfs)  # world rebuilt from the spec, tasks read off Q̄(g, g, STAY)
    assert lib.tasks == exact.tasks and lib.spec == exact.spec
    with pytest.raises(LibraryError, match="non-empty"):
        SkillLibrary.from_evfs({})
    with pytest.raises(LibraryError, match="expected an EVF"):
        SkillLibrary.from_evfs({"A": Task.full(40)})
    with pytest.raises(LibraryError, match="same skills"):
        SkillLibrary.from_evfs(exact.evfs, env, {"A": Task.full(40)})
    with pytest.raises(LibraryError, match="different world"):
        SkillLibrary.from_evfs(exact.evfs, FourRooms(slip_prob=0.1))


def test_skill_names_follow_the_books_m_a_m_b_convention():
    from boolrl.expr import is_valid_name
    from boolrl.library import skill_name

    assert [skill_name(i) for i in (0, 1, 5, 25, 26, 27, 51, 52)] == \
        ["M_a", "M_b", "M_f", "M_z", "M_aa", "M_ab", "M_az", "M_ba"]
    names = [skill_name(i) for i in range(1000)]
    assert len(set(names)) == 1000 and all(is_valid_name(n) for n in names)
    with pytest.raises(LibraryError):
        skill_name(-1)

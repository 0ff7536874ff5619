"""The KOMO-style builder: layouts, idle agents, path costs, constraints, and a solve."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from planner.nlp.komo import AgentVars, KomoBuilder, Layout


def _agents() -> list[AgentVars]:
    return [
        AgentVars("a", np.full(2, -5.0), np.full(2, 5.0), np.ones(2)),
        AgentVars("b", np.full(1, -5.0), np.full(1, 5.0), np.array([2.0])),
    ]


def test_layout_packs_and_unpacks_column_major() -> None:
    kb = KomoBuilder(_agents(), n_phases=2)
    kb.parameter("M", (2, 3))
    nlp = kb.build("t", {"max_iter": 5})
    M = np.arange(6.0).reshape(2, 3)
    p = nlp.p.pack({"M": M})
    np.testing.assert_array_equal(nlp.p.unpack(p)["M"], M)
    assert isinstance(nlp.x, Layout) and nlp.x.size == 2 * (2 + 1)


def test_idle_agents_have_no_variables_there() -> None:
    kb = KomoBuilder(_agents(), n_phases=3, idle={"b": {1, 2}})
    names = {b.name for b in kb.build("t", {"max_iter": 5}).x.blocks}
    assert "q/b/1" not in names and "q/b/2" not in names and "q/b/3" in names
    assert kb.q("b", 2) is kb.q("b", 0)


def test_a_straight_line_is_the_optimum_of_squared_steps() -> None:
    """Min Σ|q_t - q_{t-1}|² from q0 to a fixed end: equal steps."""
    kb = KomoBuilder(_agents(), n_phases=4)
    goal = kb.parameter("goal", (2, 1))
    kb.equal("end", kb.q("a", kb.switch_step(4)) - goal)
    kb.constrain("stay", kb.q("b", 4) - kb.q("b", 0), -0.1, 0.1)
    kb.path_cost(1.0)
    nlp = kb.build("line", {"max_iter": 50})
    p = nlp.p.pack({"q0/a": [0.0, 0.0], "q0/b": [1.0], "goal": [4.0, -2.0]})
    sol = nlp.solve(nlp.x.pack({}), p)
    assert sol.converged and sol.violation < 1e-6
    xs = nlp.x.unpack(sol.x)
    for t in range(1, 5):
        np.testing.assert_allclose(xs[f"q/a/{t}"].ravel(), [t * 1.0, -t * 0.5], atol=1e-6)
    assert sol.cost == pytest.approx(4 * (1 + 0.25), rel=1e-6)


def test_violation_names_the_constraint_block() -> None:
    kb = KomoBuilder(_agents(), n_phases=1)
    kb.constrain("impossible", kb.q("a", 1)[0] ** 2, -math.inf, -1.0)
    nlp = kb.build("bad", {"max_iter": 30})
    sol = nlp.solve(nlp.x.pack({}), nlp.p.pack({}))
    assert not sol.converged and sol.worst == "impossible" and sol.violation >= 1.0 - 1e-6


def test_fixed_variables_stay_put() -> None:
    kb = KomoBuilder(_agents(), n_phases=1)
    kb.cost(kb.q("a", 1) - ca.DM([3.0, 3.0]))
    nlp = kb.build("fix", {"max_iter": 30})
    x0 = nlp.x.pack({"q/a/1": [1.0, 2.0]})
    fixed = np.zeros(nlp.x.size, dtype=bool)
    fixed[nlp.x.index()["q/a/1"].start] = True
    sol = nlp.solve(x0, nlp.p.pack({}), fixed=fixed)
    np.testing.assert_allclose(nlp.x.unpack(sol.x)["q/a/1"].ravel(), [1.0, 3.0], atol=1e-6)


def test_a_stopped_solve_does_not_run() -> None:
    kb = KomoBuilder(_agents(), n_phases=1)
    nlp = kb.build("stop", {"max_iter": 30})
    sol = nlp.solve(nlp.x.pack({}), nlp.p.pack({}), should_stop=lambda: True)
    assert sol.status == "stopped" and sol.iterations == 0


def test_waypoints_within_phases_and_squared_accelerations() -> None:
    """Three waypoints per phase: switches at 3 and 6; accelerations make a smooth ramp."""
    kb = KomoBuilder(_agents()[:1], n_phases=2, steps_per_phase=3)
    assert (kb.n_steps, kb.switch_step(1), kb.switch_step(2)) == (6, 3, 6)
    kb.equal("switch", kb.q("a", kb.switch_step(1)) - ca.DM([1.0, 1.0]))
    kb.equal("end", kb.q("a", kb.switch_step(2)) - ca.DM([2.0, 2.0]))
    kb.path_cost(1.0, order=2)
    nlp = kb.build("acc", {"max_iter": 50})
    sol = nlp.solve(nlp.x.pack({}), nlp.p.pack({"q0/a": [0.0, 0.0], "q0/b": [0.0]}))
    assert sol.converged
    xs = nlp.x.unpack(sol.x)
    path = np.array([0.0] + [xs[f"q/a/{t}"][0, 0] for t in range(1, 7)])
    np.testing.assert_allclose(path[[3, 6]], [1.0, 2.0], atol=1e-6)
    assert np.all(np.diff(path) > 0)  # it moves forward between the switches


def test_the_blas_under_mumps_runs_the_threads_it_is_given(monkeypatch) -> None:
    """CasADi's bundled OpenBLAS is set to one thread before the first NLP (its fronts are
    small; a second thread spins waiting); the count is read back from the library itself."""
    import ctypes
    from pathlib import Path

    import casadi as ca

    from planner.cli import blas_threads
    from planner.nlp.komo import BLAS_THREADS, set_blas_threads

    lib = ctypes.CDLL(str(Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"))
    try:
        assert set_blas_threads(2) == 2
        assert lib.openblas_get_num_threads() == 2
        monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
        monkeypatch.delenv("MONTAGE_BLAS_THREADS", raising=False)
        assert set_blas_threads(blas_threads()) == BLAS_THREADS == 1
        assert lib.openblas_get_num_threads() == 1
        monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
        assert set_blas_threads(blas_threads()) is None  # the user's own setting stands
        assert lib.openblas_get_num_threads() == 1
    finally:
        set_blas_threads(BLAS_THREADS)


def test_a_compiled_nlp_is_found_again_by_its_definition(tmp_path, monkeypatch) -> None:
    """The first build generates C, compiles it into ``compile_dir`` and links the NLP's
    definition to the library; a second process's build of the same NLP loads the library
    through the link, without generating the code again, and solves to the same answer."""
    import shutil

    import planner.nlp.komo as komo

    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler")

    def build() -> komo.KomoNlp:
        kb = KomoBuilder(_agents(), n_phases=2)
        goal = kb.parameter("goal", (2, 1))
        kb.equal("end", kb.q("a", kb.switch_step(2)) - goal)
        kb.path_cost(1.0)
        return kb.build("tiny", {"max_iter": 50}, tmp_path)

    first = build()
    assert len(list(tmp_path.glob("tiny_*.so"))) == 1
    assert len(list(tmp_path.glob("tiny_*.link"))) == 1

    def no_codegen(*args: object) -> None:
        raise AssertionError("the code was generated again")

    monkeypatch.setattr(komo, "_compiled", no_codegen)
    second = build()
    p = first.p.pack({"q0/a": [0.0, 0.0], "q0/b": [1.0], "goal": [2.0, 1.0]})
    a, b = first.solve(first.x.pack({}), p), second.solve(second.x.pack({}), p)
    assert a.converged and b.converged
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    # Another NLP (a different goal row) is not taken for it.
    kb = KomoBuilder(_agents(), n_phases=2)
    kb.path_cost(1.0)
    with pytest.raises(AssertionError, match="generated again"):
        kb.build("tiny", {"max_iter": 50}, tmp_path)


def test_a_compiled_nlp_solves_again_under_other_options(tmp_path) -> None:
    """``with_options`` loads the same library under other IPOPT options (the benchmarks'
    side-by-side comparisons); an NLP in CasADi's virtual machine cannot."""
    import shutil

    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    kb = KomoBuilder(_agents(), n_phases=2)
    goal = kb.parameter("goal", (2, 1))
    kb.equal("end", kb.q("a", kb.switch_step(2)) - goal)
    kb.path_cost(1.0)
    nlp = kb.build("opts", {"max_iter": 50}, tmp_path)
    assert nlp.library is not None and nlp.library.parent == tmp_path
    p = nlp.p.pack({"q0/a": [0.0, 0.0], "q0/b": [1.0], "goal": [2.0, 1.0]})
    capped = nlp.with_options({"max_iter": 0})
    assert capped.library == nlp.library
    assert capped.options is not None and capped.options["ipopt.max_iter"] == 0
    assert not capped.solve(nlp.x.pack({}), p).converged  # no iteration allowed
    warm = nlp.with_options({"warm_start_init_point": "yes", "mu_init": 1e-4})
    a, b = nlp.solve(nlp.x.pack({}), p), warm.solve(nlp.x.pack({}), p)
    assert a.converged and b.converged
    np.testing.assert_allclose(a.x, b.x, atol=1e-6)
    vm = KomoBuilder(_agents(), n_phases=1).build("vm", {"max_iter": 5})
    with pytest.raises(ValueError, match="virtual machine"):
        vm.with_options({"max_iter": 1})


def _around_a_disc(curvature: bool) -> tuple[object, np.ndarray]:
    """Walk a straight line past a disc of radius 1 at the origin: the clearance row binds."""
    kb = KomoBuilder(_agents(), n_phases=2)
    q = kb.q("a", 1)
    kb.constrain("clear", ca.dot(q, q), 1.0, math.inf, curvature=curvature)
    kb.equal("end", kb.q("a", 2) - ca.DM([2.0, 0.0]))
    kb.path_cost(1.0)
    nlp = kb.build(f"disc_{curvature}", {"max_iter": 100, "tol": 1e-9})
    p = nlp.p.pack({"q0/a": [-2.0, 0.1], "q0/b": [0.0]})
    sol = nlp.solve(nlp.x.pack({"q/a/1": [0.0, 1.5]}), p)
    assert sol.converged, sol.status
    return nlp, nlp.x.unpack(sol.x)["q/a/1"].ravel()


def test_rows_without_curvature_reach_the_same_optimum() -> None:
    """A binding inequality left out of the Hessian (the Gauss–Newton reading) changes the
    steps IPOPT takes, not where it ends."""
    exact_nlp, exact = _around_a_disc(True)
    flat_nlp, flat = _around_a_disc(False)
    np.testing.assert_allclose(flat, exact, atol=1e-6)
    assert np.linalg.norm(exact) == pytest.approx(1.0, abs=1e-6)  # on the disc's rim
    # The Hessians differ by the row's curvature, 2·λ·I at q/a/1, and only there.
    x, p = np.zeros(exact_nlp.x.size), np.zeros(exact_nlp.p.size)
    lam_g = np.zeros(len(exact_nlp.lbg))
    lam_g[exact_nlp.g.index()["clear"].start] = 1.0
    H = {
        k: np.asarray(n.solver.get_function("nlp_hess_l")(x, p, 1.0, lam_g).full())
        for k, n in (("exact", exact_nlp), ("flat", flat_nlp))
    }
    i = exact_nlp.x.index()["q/a/1"].start
    D = H["exact"] - H["flat"]
    np.testing.assert_allclose(D[i : i + 2, i : i + 2], 2.0 * np.eye(2))
    D[i : i + 2, i : i + 2] = 0.0
    assert np.abs(D).max() == 0.0

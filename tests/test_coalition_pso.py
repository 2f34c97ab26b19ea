"""PSO global solution (Algorithm 4.4): particle decoding and brute-force optima."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from desim.agents.coalition import GlobalProblem, evaluate, ocfa, pso, solve_global
from desim.agents.coalition.global_problem import greedy_particle
from desim.agents.strike import roundabout_eta, roundabout_path
from tests.test_coalition_ptcfa import REQUIRED_T1, TABLE_4_1

# The example of 4.4.2 (Fig. 4.5): four UAVs, three targets.
UAV_RESOURCES = [(1, 2, 3), (2, 0, 1), (1, 3, 1), (1, 2, 1)]
TARGET_REQUIRED = [(2, 1, 0), (1, 0, 1), (0, 1, 3)]


def example_problem() -> GlobalProblem:
    rng = np.random.default_rng(45)
    return GlobalProblem.from_geometry(
        rng.uniform(0, 1000, (4, 2)), rng.uniform(-np.pi, np.pi, 4), 10.0, 50.0,
        UAV_RESOURCES, rng.uniform(0, 1000, (3, 2)), TARGET_REQUIRED,
    )


def test_thesis_particle_decodes_to_the_fig_4_6_assignment():
    # X = (300 020 100 100): U1 -> T3, U3 and U4 -> T1 in sequence 1, U2 -> T2 in 2.
    problem = example_problem()
    x = np.array([3, 0, 0, 0, 2, 0, 1, 0, 0, 1, 0, 0]).reshape(4, 3)
    ev = evaluate(problem, x)
    assert ev.faults.tolist() == [0]
    assert ev.sequence.tolist() == [[1, 2, 1]]
    assert ev.members[0].T.astype(int).tolist() == [[0, 0, 1, 1], [0, 1, 0, 0], [1, 0, 0, 0]]
    eta = problem.eta_start
    expected = [max(eta[2, 0], eta[3, 0]), eta[1, 1], eta[0, 2]]
    np.testing.assert_allclose(ev.time[0], expected)
    assert ev.objective[0] == pytest.approx(sum(expected))
    # "a particle with state (300200100100) also would have given exactly the same"
    same = evaluate(problem, np.array([3, 0, 0, 2, 0, 0, 1, 0, 0, 1, 0, 0]).reshape(4, 3))
    assert same.objective[0] == pytest.approx(ev.objective[0])
    np.testing.assert_array_equal(same.members, ev.members)


def test_faults_are_counted_and_penalised():
    problem = example_problem()
    # T1 needs (2, 1, 0): U2 alone has (2, 0, 1), short of type 2 (one fault);
    # then no target is ever assigned (three more).
    x = np.zeros((4, 3), dtype=int)
    x[1, 0] = 1
    ev = evaluate(problem, x)
    assert ev.faults.tolist() == [4]
    # A target named again after it was assigned.
    y = np.array([3, 1, 0, 0, 2, 0, 1, 0, 0, 1, 0, 0]).reshape(4, 3)
    assert evaluate(problem, y).faults.tolist() == [1]
    feasible = evaluate(problem, np.array([3, 0, 0, 0, 2, 0, 1, 0, 0, 1, 0, 0]).reshape(4, 3))
    assert ev.fitness[0] > feasible.fitness[0]


def test_later_sequences_start_from_the_previous_target_with_depleted_resources():
    # One UAV does both targets; the second leg starts at the first coalition time.
    problem = GlobalProblem(
        resources=[(2, 1)], required=[(1, 0), (1, 1)],
        eta_start=[[10.0, 50.0]], eta_leg=[[[0.0, 7.0], [8.0, 0.0]]],
    )
    ev = evaluate(problem, np.array([[1, 2]]))
    assert ev.faults.tolist() == [0]
    np.testing.assert_allclose(ev.time[0], [10.0, 17.0])
    # Holding (1, 1), after T1 it has (0, 1): short for T2, which stays unassigned.
    starved = GlobalProblem(
        resources=[(1, 1)], required=[(1, 0), (1, 1)],
        eta_start=[[10.0, 50.0]], eta_leg=[[[0.0, 7.0], [8.0, 0.0]]],
    )
    assert evaluate(starved, np.array([[1, 2]])).faults.tolist() == [2]


def test_from_geometry_uses_roundabout_times():
    rng = np.random.default_rng(2)
    pos, hdg = rng.uniform(0, 1000, (3, 2)), rng.uniform(-np.pi, np.pi, 3)
    tgt = rng.uniform(0, 1000, (2, 2))
    problem = GlobalProblem.from_geometry(pos, hdg, [8.0, 10.0, 12.0], 50.0,
                                          np.ones((3, 1)), tgt, np.ones((2, 1)))
    for i, j in itertools.product(range(3), range(2)):
        v = [8.0, 10.0, 12.0][i]
        assert problem.eta_start[i, j] == pytest.approx(
            float(roundabout_eta(pos[i], hdg[i], v, 50.0, tgt[j])))
        arrive = roundabout_path(pos[i], hdg[i], 50.0, tgt[j]).exit_heading
        assert problem.eta_leg[i, j, 1 - j] == pytest.approx(
            float(roundabout_eta(tgt[j], arrive, v, 50.0, tgt[1 - j])))
        assert problem.eta_leg[i, j, j] == 0.0


def brute_force(problem: GlobalProblem):
    N, M = problem.n_uavs, problem.n_targets
    every = np.array(list(itertools.product(range(M + 1), repeat=N * M))).reshape(-1, N, M)
    ev = evaluate(problem, every)
    k = int(np.argmin(ev.fitness))
    return ev.faults[k] == 0, float(ev.objective[k])


def tiny_problems():
    """Random feasible instances small enough to enumerate (at most 4**6 particles)."""
    out = []
    seed = 0
    while len(out) < 8:
        rng = np.random.default_rng(seed)
        seed += 1
        N, M = int(rng.integers(2, 5)), int(rng.integers(1, 4))
        if (M + 1) ** (N * M) > 5000:
            continue
        problem = GlobalProblem.from_geometry(
            rng.uniform(0, 1000, (N, 2)), rng.uniform(-np.pi, np.pi, N), 10.0, 50.0,
            rng.integers(0, 3, (N, 3)), rng.uniform(0, 1000, (M, 2)),
            rng.integers(0, 3, (M, 3)))
        feasible, best = brute_force(problem)
        if feasible:
            out.append(pytest.param(problem, best, id=f"seed{seed - 1}-N{N}-M{M}"))
    return out


@pytest.mark.parametrize("warm_start", [True, False])
@pytest.mark.parametrize(("problem", "best"), tiny_problems())
def test_pso_finds_the_brute_force_optimum(problem, best, warm_start):
    sol = solve_global(problem, seed=7, max_iter=1500, patience=600, warm_start=warm_start)
    assert sol.feasible
    assert sol.objective == pytest.approx(best)
    assert sol.mission_time == pytest.approx(max(a.coalition_time for a in sol.assignments))
    assert {a.target for a in sol.assignments} == set(problem.target_ids)


def random_problem(seed: int, N: int, M: int) -> GlobalProblem:
    rng = np.random.default_rng(seed)
    while True:  # the team holds enough in total (4.5.2 draws, redrawn)
        res, req = rng.integers(0, M // 2 + 1, (N, 3)), rng.integers(0, 4, (M, 3))
        if np.all(res.sum(axis=0) >= req.sum(axis=0)):
            break
    return GlobalProblem.from_geometry(
        rng.uniform(0, 1000, (N, 2)), rng.uniform(-np.pi, np.pi, N), 10.0, 50.0,
        res, rng.uniform(0, 1000, (M, 2)), req)


@pytest.mark.parametrize("seed", range(4))
def test_sequential_ptcfa_particle_is_consistent_and_pso_does_no_worse(seed):
    problem = random_problem(seed, 8, 5)
    x = greedy_particle(problem)
    ev = evaluate(problem, x)
    assert ev.faults.tolist() == [0]
    assert set(x[x > 0].tolist()) == set(range(1, 6))
    sol = solve_global(problem, seed=seed, max_iter=300)
    assert sol.feasible
    assert sol.objective <= ev.objective[0] + 1e-9


def test_a_target_that_needs_nothing_still_gets_a_striker():
    problem = GlobalProblem(resources=[(1,), (1,)], required=[(0,), (1,)],
                            eta_start=[[5.0, 9.0], [7.0, 3.0]], eta_leg=np.zeros((2, 2, 2)))
    x = greedy_particle(problem)
    assert evaluate(problem, x).faults.tolist() == [0]


def test_makespan_objective():
    problem = GlobalProblem(
        resources=[(1,), (1,)], required=[(1,), (1,)],
        eta_start=[[10.0, 30.0], [30.0, 10.0]],
        eta_leg=[[[0.0, 1.0], [1.0, 0.0]], [[0.0, 1.0], [1.0, 0.0]]],
    )
    sol = solve_global(problem, seed=0, max_iter=300, objective="max")
    assert sol.feasible
    assert sol.objective == pytest.approx(10.0)
    assert sol.mission_time == pytest.approx(10.0)


def test_seeded_runs_repeat_and_accept_a_generator():
    problem = example_problem()
    a = solve_global(problem, seed=11, max_iter=200)
    b = solve_global(problem, seed=np.random.default_rng(11), max_iter=200)
    np.testing.assert_array_equal(a.particle, b.particle)
    np.testing.assert_array_equal(a.history, b.history)
    assert np.all(np.diff(a.history) <= 0.0)


def test_solution_as_table():
    sol = solve_global(example_problem(), seed=1, max_iter=300)
    df = sol.to_pandas()
    assert list(df.columns) == ["target", "sequence", "uav", "coalition_time"]
    assert sorted(df["target"].unique()) == [1, 2, 3]


def test_infeasible_problem_is_reported():
    problem = GlobalProblem(resources=[(1, 0)], required=[(0, 1)],
                            eta_start=[[5.0]], eta_leg=[[[0.0]]])
    sol = solve_global(problem, seed=0, max_iter=50)
    assert not sol.feasible
    assert sol.mission_time == np.inf


def test_single_target_pso_matches_ocfa_on_table_4_1():
    assert pso(REQUIRED_T1, TABLE_4_1, seed=0) == ocfa(REQUIRED_T1, TABLE_4_1)
    assert pso((10, 9), TABLE_4_1, seed=0) is None
    assert pso((0, 0), TABLE_4_1) == ([], 0.0)

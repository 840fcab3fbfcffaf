"""benchmarks/turn_kink.py's kink-free residuals pose the reference's turn objective: the
lifted NLP's value at the least sigma is the reference's, and its derivatives are its own."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import BENCHMARKS, benchmark_script

from nohands.ocp.paths import ReferenceTurn


@pytest.fixture(scope="module")
def turn_kink():
    return benchmark_script("turn_kink")


def test_arc_lift_is_the_arc_and_its_derivatives(turn_kink):
    r = 6.0
    sigma = np.linspace(0.0, 3.0, 301)
    g, first, second = turn_kink.arc_lift(sigma, r)
    x = 12.0 - sigma**2
    arc = x >= 6.0
    assert np.allclose((r - g)[arc], ReferenceTurn(6.0, r).y(x)[arc], atol=1e-12)
    assert np.allclose(g[~arc], r)  # y_path = 0 before the arc
    eps, inner = 1e-6, sigma > 1e-3
    for value, derivative in ((0, first), (1, second)):
        up, down = (turn_kink.arc_lift(sigma + d, r)[value] for d in (eps, -eps))
        assert np.allclose(((up - down) / (2 * eps))[inner], derivative[inner], atol=1e-6)


def test_lifted_nlp_is_the_reference_objective_with_its_own_derivatives(turn_kink,
                                                                         monkeypatch):
    import nohands.ocp.attempt as attempt

    monkeypatch.setattr(attempt, "EXACT_MAX_ITER", attempt.EXACT_MAX_ITER)  # _setup sets it
    _, problem, weights, free = turn_kink._setup("single-pin", "turn", 10, 20)
    s, r = problem.path.s, problem.path.r
    x_of, y_of = turn_kink._columns(problem)
    rng = np.random.default_rng(0)
    free = free + 0.01 * rng.standard_normal(free.size)
    lifted = turn_kink.first_sides(problem, free, 0.3)
    assert 0 < lifted.sum() < problem.nodes
    tracking = problem.cost.interval * problem.cost.coefficients(weights)[
        problem.cost.names.index("tracking")]
    with problem.weighted(weights):
        reference = problem.objective(free, weights)
        problem.cost.use_path(turn_kink.lifted_path(s, r, lifted))
        columns = np.arange(problem.nodes)
        nlp = turn_kink.LiftedNLP(problem.bounded_nlp(*problem.bound_arrays()), lifted,
                                  columns + x_of.start, columns + y_of.start, s + r, r,
                                  tracking)
        sigma = np.sqrt(np.maximum(s + r - free[x_of][lifted], 0.0)) + 0.05
        z = np.concatenate([free, sigma])
        least = np.concatenate([free, sigma - 0.05])
        assert nlp.objective(least) == pytest.approx(reference, rel=1e-12)
        m, n = nlp._m, nlp._n
        lam = rng.standard_normal(m)
        jr, jc = nlp.jacobianstructure()
        hr, hc = nlp.hessianstructure()
        assert np.all(hr >= hc)

        def lagrangian_gradient(point):
            jacobian = sp.coo_matrix((nlp.jacobian(point), (jr, jc)), shape=(m, n))
            return nlp.gradient(point) + jacobian.T @ lam

        hessian = sp.coo_matrix((nlp.hessian(z, lam, 1.0), (hr, hc)), shape=(n, n)).toarray()
        hessian = hessian + np.tril(hessian, -1).T
        eps = 1e-7
        for i in [*nlp.s, *nlp.y[:3], *nlp.x[:3]]:
            step = np.zeros(n)
            step[i] = eps
            assert (nlp.objective(z + step) - nlp.objective(z - step)) / (2 * eps) == \
                pytest.approx(nlp.gradient(z)[i], abs=1e-6)
            column = (lagrangian_gradient(z + step) - lagrangian_gradient(z - step)) / (2 * eps)
            assert np.allclose(column, hessian[:, i], atol=1e-5)


def test_the_script_loads_nohands_before_numpy():
    """nohands' kernel pins (nohands/__init__.py) hold only if set before numpy loads; the
    script solves in-process, so it imports nohands first (else on an AVX-512 machine its
    rows leave the plain command's IPOPT path)."""
    import ast

    tree = ast.parse((BENCHMARKS / "turn_kink.py").read_text())
    modules = [alias.name if isinstance(node, ast.Import) else node.module
               for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))
               for alias in node.names]
    assert modules.index("nohands") < modules.index("numpy")


def test_slack_relaxes_only_the_bound_beyond(turn_kink, monkeypatch):
    """``slack`` moves the beyond nodes' bound to x >= k - slack (the script's relaxation of
    the sides loop's passes); the nodes before keep x <= k."""
    import nohands.ocp.attempt as attempt
    from nohands.ocp.attempt import Attempt
    from nohands.ocp.sides import path_columns, solve_sided

    monkeypatch.setattr(attempt, "EXACT_MAX_ITER", attempt.EXACT_MAX_ITER)  # _setup sets it
    _, problem, weights, _ = turn_kink._setup("single-pin", "turn", 10, 20)
    x_of, y_of = path_columns(problem)
    path = problem.cost.path
    k = path.s + path.r
    guess = np.zeros(problem.nlp_size)
    guess[x_of] = guess[y_of] = np.linspace(0.0, 12.0, problem.nodes)
    posed = {}

    def run_once(p, free, w, warm, hessian, limit):
        beyond = p.cost.path.beyond
        posed.update(lower=p.nlp.lower_bound[x_of][beyond],
                     upper=p.nlp.upper_bound[x_of][~beyond])
        return Attempt(free, 0, "ok", 0.0, 0.0, 1, "exact", 0.1, False, dict(w))

    monkeypatch.setattr(attempt, "run_once", run_once)
    solve_sided(problem, guess, weights, turn_kink.relaxed_once(10, slack=1e-3))
    assert posed["lower"].size and np.all(posed["lower"] == pytest.approx(k - 1e-3))
    assert posed["upper"].size and np.all(posed["upper"] <= k)
    assert problem.nlp.lower_bound[x_of].min() < k - 1e-3  # given back as it was

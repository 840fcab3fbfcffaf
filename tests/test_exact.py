"""The exact-Hessian backend against the opty (limited-memory) backend: the same NLP
(constraints and Jacobian at a random point), a Hessian that matches finite differences of
the Lagrangian's gradient, and the same optimum on small problems.

opty compiles its Cython modules here unoptimised (``quick_opty`` below: about a third of
the CPU time of its -O3 build), into a folder of their own in the cache."""
from __future__ import annotations

import os

import numpy as np
import pytest
from scipy import sparse

from nohands.config import ModelSpec, SolverSpec, parse_model
from nohands.data import cache_dir
from nohands.model import build_model
from nohands.ocp import make_task
from nohands.ocp.exact import interval_functions
from nohands.ocp.guess import initial_guess
from nohands.ocp.paths import LaneSwitch, Polyline, Sampled, Turn
from nohands.ocp.problem import CONVENTIONS, CollocationProblem
from nohands.parameters import load_parameters
from nohands.units import kmh


@pytest.fixture(scope="module", autouse=True)
def quick_opty():
    """opty's modules compiled at -O0 without debug information (CFLAGS come last on the
    compiler's command line): a first Single-Pin problem takes ~30 s of CPU instead of
    ~100 s, with the same code. They go to ``opty-quick/`` in the cache, not ``opty/``:
    opty finds a cached module by its code alone, so a solve would otherwise take the
    unoptimised one."""
    import nohands.ocp.problem as problem_module

    def folder(*parts: str):
        return cache_dir(*(("opty-quick",) if parts == ("opty",) else parts))

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CFLAGS", f"{os.environ.get('CFLAGS', '')} -O0 -g0".strip())
        patch.setattr(problem_module, "cache_dir", folder)
        yield


def _problems(profile: str, method: str, nodes: int, task: str = "lane-switch",
              backends: tuple[str, ...] = ("exact", "opty")):
    spec = ModelSpec(rider=parse_model("single-pin"))
    model = build_model(spec)
    parameters = load_parameters("Browser", "Jason", profile, spec.rider)
    values = model.values(parameters)
    spec_task = make_task(task, speed=kmh(14.0), nodes=nodes, tracking_weight=20.0)
    return {backend: CollocationProblem(model, values, spec_task,
                                        SolverSpec(backend=backend, method=method),
                                        CONVENTIONS[profile], parameters.benchmark)
            for backend in backends}


def _matrix(values, structure, shape):
    return sparse.coo_matrix((values, structure), shape=shape).toarray()


@pytest.fixture(scope="module")
def default_problems(data_path):
    """Both backends' default-profile lane switch on 60 nodes, shared: opty's problem takes
    about 20 s to build even with its module cached (SymPy generates its code anew)."""
    return _problems("default", "backward-euler", 60)


@pytest.mark.parametrize("profile, method", [
    ("default", "backward-euler"),
    pytest.param("thesis-2025", "backward-euler", marks=pytest.mark.slow),
    pytest.param("thesis-2025", "midpoint", marks=pytest.mark.slow)])
def test_same_nlp_as_opty(data_path, request, profile, method):
    """At a random point. The default run compares the default profile's problem (the one
    ``test_backends_reach_the_same_optimum`` solves); the slow run the thesis profile's (its
    own start node and bounds) and the midpoint rule (opty's second build; the default run
    checks it against backward Euler, ``test_midpoint_is_backward_euler_at_the_mean``)."""
    problems = (request.getfixturevalue("default_problems") if profile == "default" else
                _problems(profile, method, 25))
    exact, opty = problems["exact"].nlp, problems["opty"].nlp
    rng = np.random.default_rng(3)
    free = initial_guess(problems["exact"], "path") + 0.05 * rng.standard_normal(
        exact.num_free)
    dynamics = exact.n_eq * exact.intervals
    ours, theirs = exact.constraints(free), opty.constraints(free)
    assert ours.shape == theirs.shape
    np.testing.assert_allclose(ours[:dynamics], theirs[:dynamics], atol=1e-9)
    np.testing.assert_allclose(np.sort(ours[dynamics:]), np.sort(theirs[dynamics:]),
                               atol=1e-12)
    shape = (ours.size, free.size)
    jac = _matrix(exact.jacobian(free), exact.jacobianstructure(), shape)
    jac_opty = _matrix(opty.jacobian(free), opty.jacobianstructure(), shape)
    np.testing.assert_allclose(jac[:dynamics], jac_opty[:dynamics], atol=1e-8)
    np.testing.assert_array_equal(exact.lower_bound, np.clip(opty.lower_bound, -1e20, 1e20))


def test_midpoint_is_backward_euler_at_the_mean(data_path):
    """The midpoint NLP (opty's rule: the equations at the mean of nodes k-1 and k, the
    rates their difference over h) from the backward-Euler residual (opty's above): its
    dynamics rows are that residual at each interval's mean state, input and known values
    with the interval's rates; its Jacobian matches central differences; its bounds are
    backward Euler's."""
    problems = {method: _problems("thesis-2025", method, 25, backends=("exact",))["exact"]
                for method in ("midpoint", "backward-euler")}
    problem = problems["midpoint"]
    mid, euler = problem.nlp, problems["backward-euler"].nlp
    rng = np.random.default_rng(3)
    free = initial_guess(problem, "path") + 0.05 * rng.standard_normal(mid.num_free)
    n, m = len(problem.state_names), len(problem.input_names)
    assert mid.n_eq == euler.n_eq == n and mid.intervals == euler.intervals == 24
    dynamics = mid.n_eq * mid.intervals
    found = mid.constraints(free)
    v = free[mid._columns]  # (x_k, x_k-1, r_k, r_k-1) per interval
    x, x_prev, r, r_prev = v[:n], v[n:2 * n], v[2 * n:2 * n + m], v[2 * n + m:]
    x_mean, r_mean = (x + x_prev) / 2, (r + r_prev) / 2
    nk = mid._known.shape[0] // 2
    k_mean = (mid._known[:nk] + mid._known[nk:]) / 2
    at_mean = np.vstack([x_mean, x_mean - (x - x_prev), r_mean, r_mean])
    residual = interval_functions(problem.model, "backward-euler").residual.map(
        mid.intervals)(at_mean, np.vstack([k_mean, k_mean]), mid._constants,
                       problem.interval).full()
    scale = max(1.0, float(np.max(np.abs(residual))))
    np.testing.assert_allclose(found[:dynamics].reshape(n, -1), residual, rtol=0,
                               atol=1e-12 * scale)
    np.testing.assert_array_equal(mid.lower_bound, euler.lower_bound)
    np.testing.assert_array_equal(mid.upper_bound, euler.upper_bound)
    jac = _matrix(mid.jacobian(free), mid.jacobianstructure(), (found.size, free.size))
    step = 1e-6
    for column in rng.choice(free.size, 40, replace=False):
        offset = np.zeros_like(free)
        offset[column] = step
        estimate = (mid.constraints(free + offset) - mid.constraints(free - offset)) / (
            2 * step)
        np.testing.assert_allclose(jac[:, column], estimate,
                                   atol=1e-6 * max(1.0, np.max(np.abs(estimate))))


def test_hessian_matches_finite_differences(data_path):
    problem = _problems("default", "backward-euler", 20, "turn", ("exact",))["exact"]
    nlp = problem.nlp
    rng = np.random.default_rng(4)
    free = initial_guess(problem, "path") + 0.05 * rng.standard_normal(nlp.num_free)
    lagrange, sigma = rng.standard_normal(nlp.n_eq * nlp.intervals + len(nlp._instance.values)), 0.7
    lower = _matrix(nlp.hessian(free, lagrange, sigma), nlp.hessianstructure(),
                    (free.size, free.size))
    hessian = lower + np.tril(lower, -1).T
    shape = (lagrange.size, free.size)

    def gradient(z):
        return sigma * nlp.gradient(z) + _matrix(nlp.jacobian(z), nlp.jacobianstructure(),
                                                 shape).T @ lagrange

    step = 1e-6
    for column in rng.choice(free.size, 30, replace=False):
        offset = np.zeros_like(free)
        offset[column] = step
        estimate = (gradient(free + offset) - gradient(free - offset)) / (2 * step)
        np.testing.assert_allclose(hessian[:, column], estimate,
                                   atol=1e-6 * max(1.0, np.max(np.abs(estimate))))


@pytest.mark.parametrize("path", [LaneSwitch(), Turn(),
                                  Sampled([(0, 0), (5, 1), (10, -1), (15, 0)]),
                                  Polyline([(0, 0), (6, 0), (10, 5), (10, 12)])])
def test_path_residual_hessian(path):
    rng = np.random.default_rng(5)
    x, y = rng.uniform(0.5, 14.5, 200), rng.uniform(-1.5, 6.0, 200)
    step = 1e-6
    exx, exy, eyy = path.residual_hessian(x, y)
    for derivative, (dx, dy) in ((1, (step, 0.0)), (2, (0.0, step))):
        plus, minus = path.residual(x + dx, y + dy), path.residual(x - dx, y - dy)
        estimate_x = (plus[1] - minus[1]) / (2 * step)
        estimate_y = (plus[2] - minus[2]) / (2 * step)
        smooth = np.abs(estimate_x) < 1e3  # away from kinks of piecewise residuals
        if derivative == 1:
            np.testing.assert_allclose(exx[smooth], estimate_x[smooth], atol=1e-5)
            np.testing.assert_allclose(exy[smooth], estimate_y[smooth], atol=1e-5)
        else:
            np.testing.assert_allclose(eyy[smooth], estimate_y[smooth], atol=1e-5)


@pytest.mark.parametrize("profile", ["default",
                                     pytest.param("thesis-2025", marks=pytest.mark.slow)])
def test_backends_reach_the_same_optimum(data_path, request, profile):
    """Both backends pose the same NLP: each converges from the same guess to a feasible
    optimum; the exact backend's optimum has the same objective and constraint residual in
    opty's NLP; opty's optimum, warm-started in the exact backend, stays the optimum to 1e-6.
    (The limited-memory path is chaotic at round-off: a 1e-15 change of the gradient can
    send it to another local optimum, so the two optima are not compared directly.)
    The thesis profile (200 nodes, ~25 s) is slow, like the comparison of its NLP with
    opty's (``test_same_nlp_as_opty``)."""
    # thesis-2025's reference bounds need a finer grid (test_ocp.py, node 2 test)
    problems = (request.getfixturevalue("default_problems") if profile == "default" else
                _problems(profile, "backward-euler", 200))
    found = {}
    for backend, problem in problems.items():
        free, info = problem.nlp.solve(initial_guess(problem, "path"))
        assert info["status"] == 0, (backend, info["status_msg"])
        assert problem.max_violation(free) < 1e-8
        found[backend] = free, info
    opty = found["opty"][1]["obj_val"]
    exact_free, exact_info = found["exact"]
    assert problems["opty"].nlp.objective(exact_free) == pytest.approx(
        exact_info["obj_val"], rel=1e-12)
    assert np.max(np.abs(problems["opty"].nlp.constraints(exact_free))) < 1e-8
    nlp, (free, info) = problems["exact"].nlp, found["opty"]
    for key, value in (("warm_start_init_point", "yes"), ("mu_init", 1e-6)):
        nlp.add_option(key, value)
    _, polished = nlp.solve(free, lagrange=info["mult_g"], zl=info["mult_x_L"],
                            zu=info["mult_x_U"])
    assert polished["status"] == 0
    assert polished["obj_val"] == pytest.approx(opty, rel=1e-6)


def test_thesis_initial_rates_are_implied(data_path):
    """The reference also fixes y' and yaw' at its initial node, which the velocity
    constraints there already imply: with them the constraint Jacobian is rank-deficient
    (by two), without them (what nohands poses) it has full rank, in both profiles."""
    for profile in ("thesis-2025", "default"):
        problem = _problems(profile, "backward-euler", 20, backends=("exact",))["exact"]
        nlp = problem.nlp
        free = initial_guess(problem, "path")
        rows = nlp.n_eq * nlp.intervals + len(nlp._instance.values)
        jac = _matrix(nlp.jacobian(free), nlp.jacobianstructure(), (rows, free.size))
        singular = np.linalg.svd(jac, compute_uv=False)
        assert singular[-1] > 1e-6 * singular[0], profile
        if profile == "thesis-2025":
            node = problem.conventions.initial_node
            extra = np.zeros((2, free.size))
            for row, name in enumerate(("y_rate", "yaw_rate")):
                extra[row, problem.state_names.index(name) * problem.nodes + node] = 1.0
            singular = np.linalg.svd(np.vstack([jac, extra]), compute_uv=False)
            assert np.sum(singular < 1e-10 * singular[0]) == 2


def test_compiled_code_is_cached_and_survives_corruption(data_path, tmp_path, monkeypatch):
    from nohands.data import cache_dir
    from nohands.ocp.exact import _key

    model = build_model(ModelSpec(rider=parse_model("single-pin")))
    first = interval_functions(model)
    again = interval_functions(model)
    assert not again.compiled and again.constants == first.constants
    assert first.level == again.level == "quick"  # NOHANDS_COMPILE=quick in the tests
    # this model's entries only: other processes (pytest-xdist workers) write into the folder
    entries = list(cache_dir("casadi").glob(f"{_key(model, 'backward-euler')}.*"))
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    for entry in entries:  # the sparsity patterns unreadable, the library cut short
        target = cache_dir("casadi") / entry.name
        data = entry.read_bytes()
        target.write_bytes(b"not an archive" if entry.suffix == ".npz" else
                           data[:len(data) // 2] if entry.suffix == ".so" else data)
    rebuilt = interval_functions(model)
    assert rebuilt.compiled
    np.testing.assert_array_equal(rebuilt.hess_rows, first.hess_rows)
    assert not interval_functions(model).compiled


def _plain(nlp, problem):
    """The NLP's callbacks recomputed the plain way (mapped CasADi calls on DM, every term
    evaluated afresh), without the bound buffers and caches of the optimised ones."""
    from nohands.ocp.objective import _generate

    f = interval_functions(problem.model, problem.solver.method)
    args = (nlp._known, nlp._constants, problem.interval)
    columns, cost = nlp._columns, problem.cost

    def terms(free, second):
        x, y = free[cost._coordinates]
        e, ex, ey = problem.path.residual(x, y)
        jet = [ex, ey, *(problem.path.residual_hessian(x, y) if second else [0 * x] * 3)]
        for term, g, c in zip(cost.terms, cost._generated,
                              cost.coefficients(problem.weights), strict=True):
            (first, hessian), *_ = _generate(term, cost.states, cost.inputs, cost.splits)
            count = cost.nodes - term.span + 1
            nodes = [slice(j, j + count) for j in range(term.span)]
            path = g.uses_path
            inputs = (free[g.gather.T], np.vstack([e[n] if path else 0 * e[n] for n in nodes]),
                      np.vstack([np.asarray(d)[n] * path for n in nodes for d in jet]),
                      problem.interval)
            yield c, g, [o.full() for o in first.map(count)(*inputs)], hessian.map(count)(
                *inputs).full()

    def objective(free):
        return float(sum(c * (problem.interval * float(np.sum(out[0])))
                         for c, _, out, _ in terms(free, False)))

    def gradient(free):
        grad = np.zeros(free.size)
        for c, g, out, _ in terms(free, False):
            grad += np.bincount(g.grad_index.ravel(),
                                weights=(problem.interval * c * out[1]).ravel(),
                                minlength=free.size)
        return grad

    def constraints(free):
        res = f.residual.map(nlp.intervals)(free[columns], *args).full()
        return np.concatenate([res.ravel(), nlp._instance.residual(free)])

    def jacobian(free):
        jac = f.jacobian.map(nlp.intervals)(free[columns], *args).full()
        return np.concatenate([jac.ravel(), nlp._instance.coefficients])

    def hessian(free, lagrange, obj_factor):
        lam = lagrange[:nlp.n_eq * nlp.intervals].reshape(nlp.n_eq, -1)
        local = f.hessian.map(nlp.intervals)(free[columns], *args, lam).full()
        parts = [(problem.interval * c * out).ravel() for c, _, _, out in terms(free, True)]
        cost_values = np.bincount(cost._hess_slots, weights=np.concatenate(parts),
                                  minlength=len(cost.hessian_structure()[0]))
        return np.bincount(nlp._hess_slots, minlength=len(nlp.hessianstructure()[0]),
                           weights=np.concatenate([local.ravel(), obj_factor * cost_values]))

    return dict(objective=objective, gradient=gradient, constraints=constraints,
                jacobian=jacobian, hessian=hessian)


def test_buffered_callbacks_equal_a_plain_recomputation(data_path):
    """The callbacks (bound buffers, one remembered point) return exactly what a plain
    recomputation does, in any order of calls and points, so IPOPT takes the same steps."""
    problem = _problems("thesis-2025", "backward-euler", 25, backends=("exact",))["exact"]
    nlp, plain = problem.nlp, _plain(problem.nlp, problem)
    rng = np.random.default_rng(6)
    base = initial_guess(problem, "path")
    points = [base + 0.05 * rng.standard_normal(base.size) for _ in range(3)]
    lagrange = rng.standard_normal(nlp.n_eq * nlp.intervals + len(nlp._instance.values))
    order = ["objective", "gradient", "hessian", "constraints", "jacobian", "gradient",
             "objective", "hessian", "hessian", "objective"]
    with problem.weighted({"tracking": 7.0}):
        for step, name in enumerate(order * 2):
            free = points[step % len(points) if step % 4 else 0].copy()
            args = (free, lagrange, 0.3 + step) if name == "hessian" else (free,)
            found, expected = getattr(nlp, name)(*args), plain[name](*args)
            np.testing.assert_array_equal(found, expected, err_msg=f"{step}: {name}")
            if name in ("constraints", "jacobian", "hessian"):  # fresh arrays each call
                assert not np.shares_memory(found, getattr(nlp, name)(*args))

"""The ``exact`` backend: collocation NLP with the exact Hessian of the Lagrangian.

The model's implicit equations ``f(x, x', r, known; p) = 0`` become CasADi functions of one
collocation interval (nodes k-1 and k): the residual, its Jacobian and the lower triangle of
the Hessian of ``lambda^T f``, all with respect to the interval's variables
``v = (x_k, x_{k-1}, r_k, r_{k-1})``. They are generated as C once per model and method,
compiled (``nohands.native``: quick first, optimised later) and cached on disk, and
evaluated over all intervals in one call, on ``NOHANDS_THREADS`` threads
(``nohands.ocp.buffers.NativeMap``).
The discretisation is opty's (backward Euler: f at node k; midpoint: at the average of k-1
and k), so both backends pose the same NLP. IPOPT is the same build as opty's
(cyipopt-wheels' library), called through its C interface (``nohands.ocp.ipopt_c``).
"""
from __future__ import annotations

import inspect
import os
import tempfile
import time
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np

from nohands import sympy_casadi
from nohands.data import cache_dir
from nohands.files import content_key, is_sealed, locked, seal
from nohands.model.build import TIME, model_cache_key
from nohands.native import library_for, threads
from nohands.ocp.buffers import NativeMap
from nohands.ocp.ipopt_c import IpoptNLP
from nohands.sympy_casadi import to_casadi

__all__ = ["ExactNLP", "IntervalFunctions", "interval_functions"]

INFINITY = 1e20  # IPOPT's "no bound"
CODE_FORMAT = 3
FUNCTIONS = ("nh_residual", "nh_jacobian", "nh_hessian")  # a C file each


@dataclass(frozen=True)
class IntervalFunctions:
    """Compiled per-interval functions and their sparsity (local row, column indices)."""

    residual: object
    jacobian: object
    hessian: object
    jac_rows: np.ndarray
    jac_cols: np.ndarray
    hess_rows: np.ndarray
    hess_cols: np.ndarray
    constants: tuple[str, ...]
    compile_s: float
    compiled: bool
    level: str  # the compiled code's: "quick" or "optimised" (nohands.native)
    library: Path


def _casadi_functions(model, method: str):
    """Symbolic CasADi (SX) functions of one interval built from the model's SymPy EoM
    (translated node by node, then CasADi's common-subexpression elimination)."""
    import casadi as ca

    t = TIME
    n, m, nk = len(model.states), len(model.inputs), len(model.known)
    constants = sorted(model.constants, key=lambda s: s.name)
    cur, prev = ca.SX.sym("x", n), ca.SX.sym("xp", n)
    r_cur, r_prev = ca.SX.sym("r", m), ca.SX.sym("rp", m)
    k_cur, k_prev = ca.SX.sym("k", nk), ca.SX.sym("kp", nk)
    p, h = ca.SX.sym("p", len(constants)), ca.SX.sym("h")
    if method == "backward-euler":
        at, inputs, known = cur, r_cur, k_cur
    else:
        at, inputs, known = (cur + prev) / 2, (r_cur + r_prev) / 2, (k_cur + k_prev) / 2
    rates = (cur - prev) / h
    leaves = {s: at[i] for i, s in enumerate(model.states)}
    leaves.update({s.diff(t): rates[i] for i, s in enumerate(model.states)})
    leaves.update({s: inputs[i] for i, s in enumerate(model.inputs.values())})
    leaves.update({s: known[i] for i, s in enumerate(model.known.values())})
    leaves.update({s: p[i] for i, s in enumerate(constants)})
    residual = ca.cse(ca.vertcat(*to_casadi(list(model.eom), leaves)))
    v, kk = ca.vertcat(cur, prev, r_cur, r_prev), ca.vertcat(k_cur, k_prev)
    lam = ca.SX.sym("lam", residual.shape[0])
    jac = ca.jacobian(residual, v)
    hess = ca.tril(ca.hessian(ca.dot(lam, residual), v)[0])
    jr, jc = jac.sparsity().get_triplet()
    hr, hc = hess.sparsity().get_triplet()
    built = (ca.Function("nh_residual", [v, kk, p, h], [residual]),
             ca.Function("nh_jacobian", [v, kk, p, h], [ca.cse(ca.vertcat(*jac.nonzeros()))]),
             ca.Function("nh_hessian", [v, kk, p, h, lam],
                         [ca.cse(ca.vertcat(*hess.nonzeros()))]))
    return built, (jr, jc, hr, hc), tuple(s.name for s in constants)


def _key(model, method: str) -> str:
    payload = {"model": model_cache_key(model.spec), "method": method,
               "format": CODE_FORMAT,
               "source": [inspect.getsource(_casadi_functions), inspect.getsource(sympy_casadi)],
               "versions": {name: version(name) for name in ("casadi", "sympy")}}
    return content_key(payload)


def interval_functions(model, method: str = "backward-euler") -> IntervalFunctions:
    """The compiled interval functions of ``model``: C and sparsity generated on a cache
    miss, the library compiled quick or optimised by ``nohands.native.library_for``; a
    corrupted cache entry is rebuilt."""
    import casadi as ca

    folder = cache_dir("casadi")
    stem = folder / _key(model, method)
    sources = [stem.with_name(f"{stem.name}.{name}.c") for name in FUNCTIONS]
    patterns = stem.with_name(f"{stem.name}.npz")
    start, generated = time.perf_counter(), False
    with locked(patterns):
        if not is_sealed(*sources, patterns):
            _generate(model, method, sources, patterns)
            generated = True
    library, level, compiled = library_for(stem, sources)
    try:
        with np.load(patterns) as data:
            sparsity = [data[name] for name in ("jr", "jc", "hr", "hc")]
            constants = tuple(str(c) for c in data["constants"])
        loaded = [ca.external(name, str(library)) for name in FUNCTIONS]
    except Exception:  # unreadable entry: rebuild once
        for path in (*sources, patterns, library):
            path.unlink(missing_ok=True)
        if generated or compiled:
            raise
        return interval_functions(model, method)
    return IntervalFunctions(*loaded, *sparsity, constants, time.perf_counter() - start,
                             generated or compiled, level, library)


def _generate(model, method: str, sources: list[Path], patterns: Path) -> None:
    """Generate the C of the interval functions (a file each) and their sparsity; store and
    seal them."""
    import casadi as ca

    functions, (jr, jc, hr, hc), constants = _casadi_functions(model, method)
    with tempfile.TemporaryDirectory(dir=patterns.parent) as work:
        for function, source in zip(functions, sources, strict=True):
            generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
            generator.add(function)
            generator.generate(work + os.sep)
            os.replace(Path(work) / f"{function.name()}.c", source)
        np.savez(Path(work) / "patterns.npz", jr=jr, jc=jc, hr=hr, hc=hc,
                 constants=np.array(constants))
        os.replace(Path(work) / "patterns.npz", patterns)
    seal(*sources, patterns)


class ExactNLP(IpoptNLP):
    """The collocation NLP of a ``CollocationProblem`` with exact derivatives.

    Free vector as opty's: states (state-major, node-minor), then the inputs in model order,
    then the work measure's power splits (``CollocationProblem.split_columns``).
    Constraints: the EoM residual of every interval (equation-major), the work measure's
    power splits ``p+ - p- - r omega = 0`` at every node (split-major; none for other
    measures), then the problem's linear instance constraints ``rows @ free = values``.
    Variable bounds: the problem's, or ``bounds`` (lower, upper) if given.
    """

    def __init__(self, problem, functions: IntervalFunctions, bounds=None) -> None:
        self.problem = problem
        nodes, n, m = problem.nodes, len(problem.state_names), len(problem.input_names)
        self.num_free = problem.nlp_size
        self.intervals = nodes - 1
        by_name = {s.name: v for s, v in problem.values.items()}
        self._constants = np.array([by_name[c] for c in functions.constants])
        known = np.array([problem.known[name] for name in problem.model.known]).reshape(
            -1, nodes)
        self._known = np.vstack([known[:, 1:], known[:, :-1]])
        self.n_eq = functions.residual.size1_out(0)
        k = np.arange(1, nodes)
        state_cols = np.arange(n)[:, None] * nodes
        input_cols = n * nodes + np.arange(m)[:, None] * nodes
        self._columns = np.vstack([state_cols + k, state_cols + k - 1,
                                   input_cols + k, input_cols + k - 1])  # (d, intervals)
        # bound in/out buffers: CasADi's column-major (rows, intervals) is C-order
        # (intervals, rows); constants and h are shared by all intervals (not repeated)
        self._gather = np.ascontiguousarray(self._columns.T)
        self._v = np.empty(self._gather.shape)
        self._lam = np.empty((self.intervals, self.n_eq))
        shared = [np.ascontiguousarray(self._known.T), np.asarray(self._constants, float),
                  np.array([float(problem.interval)])]
        self.threads = threads()
        self._residual, self._jacobian, self._hessian = (
            NativeMap(functions.library, f, self.intervals, [self._v, *shared, *extra],
                      shared=(2, 3), threads=self.threads)
            for f, extra in ((functions.residual, ()), (functions.jacobian, ()),
                             (functions.hessian, (self._lam,))))
        self._instance = problem.linear_instance_constraints()
        self._split = problem.split_columns()  # (positive, negative, input, rate) x (s, N)
        self._dynamics = self.n_eq * self.intervals
        self._splits = self._split[0].size
        self._jac_structure = self._jacobian_structure(functions)
        self._hess_structure, self._hess_slots = self._hessian_structure(functions)
        self._contributions = np.empty(len(self._hess_slots))
        self.lower_bound, self.upper_bound = problem.bound_arrays() if bounds is None else bounds
        m_con = self.num_constraints = (self._dynamics + self._splits +
                                        len(self._instance.values))
        super().__init__(n=self.num_free, m=m_con, lb=self.lower_bound,
                         ub=self.upper_bound, cl=np.zeros(m_con), cu=np.zeros(m_con))

    # --- structure -------------------------------------------------------------------------
    def _jacobian_structure(self, f: IntervalFunctions):
        interval = np.arange(self.intervals)
        rows = (f.jac_rows[:, None] * self.intervals + interval).ravel()
        cols = self._columns[f.jac_cols].ravel()
        split_rows = self._dynamics + np.tile(np.arange(self._splits), 4)
        offset = self._dynamics + self._splits
        return (np.concatenate([rows, split_rows, self._instance.rows + offset]).astype(np.int64),
                np.concatenate([cols, self._split.ravel(), self._instance.cols]).astype(np.int64))

    def _hessian_structure(self, f: IntervalFunctions):
        """Unique lower-triangle entries of the Lagrangian's Hessian, and for each
        contribution (dynamics, then objective) the slot it adds to."""
        a, b = self._columns[f.hess_rows].ravel(), self._columns[f.hess_cols].ravel()
        r, w = self._split[2].ravel(), self._split[3].ravel()  # -lambda r omega: (r, omega)
        obj_rows, obj_cols = self.problem.cost.hessian_structure()
        rows = np.concatenate([np.maximum(a, b), np.maximum(r, w), obj_rows])
        cols = np.concatenate([np.minimum(a, b), np.minimum(r, w), obj_cols])
        unique, slots = np.unique(rows * self.num_free + cols, return_inverse=True)
        return (unique // self.num_free, unique % self.num_free), slots

    def jacobianstructure(self):
        return self._jac_structure

    def hessianstructure(self):
        return self._hess_structure

    # --- evaluation --------------------------------------------------------------------------
    # Each call gathers the intervals' variables into the bound input (no allocation) and
    # returns a fresh array in the documented order (equation- or entry-major).
    def objective(self, free):
        return self.problem.cost.value(free, self.problem.weights)

    def gradient(self, free):
        return self.problem.cost.gradient(free, self.problem.weights)

    def _at(self, free) -> None:
        np.take(np.asarray(free, dtype=float), self._gather, out=self._v)

    def constraints(self, free):
        self._at(free)
        free = np.asarray(free, dtype=float)
        split = self._dynamics + self._splits
        values = np.empty(split + len(self._instance.values))
        values[:self._dynamics].reshape(self.n_eq, -1)[...] = self._residual()[0].T
        positive, negative, torque, rate = (free[c].ravel() for c in self._split)
        values[self._dynamics:split] = positive - negative - torque * rate
        values[split:] = self._instance.residual(free)
        return values

    def jacobian(self, free):
        self._at(free)
        local = self._jacobian()[0]
        free, split = np.asarray(free, dtype=float), local.size + 4 * self._splits
        values = np.empty(split + len(self._instance.coefficients))
        values[:local.size].reshape(-1, self.intervals)[...] = local.T
        torque, rate = (free[c].ravel() for c in self._split[2:])
        values[local.size:split] = np.concatenate([np.ones(self._splits),
                                                   -np.ones(self._splits), -rate, -torque])
        values[split:] = self._instance.coefficients
        return values

    def hessian(self, free, lagrange, obj_factor):
        self._at(free)
        self._lam[...] = np.asarray(lagrange)[:self._dynamics].reshape(self.n_eq, -1).T
        local, contributions = self._hessian()[0], self._contributions
        contributions[:local.size].reshape(-1, self.intervals)[...] = local.T
        split = local.size + self._splits
        contributions[local.size:split] = -np.asarray(lagrange)[
            self._dynamics:self._dynamics + self._splits]
        np.multiply(obj_factor, self.problem.cost.hessian_values(free, self.problem.weights),
                    out=contributions[split:])
        return np.bincount(self._hess_slots, weights=contributions,
                           minlength=len(self._hess_structure[0]))

    def intermediate(self, alg_mod, iter_count, obj_value, inf_pr, inf_du, *args):
        return self.problem._intermediate(alg_mod, iter_count, obj_value, inf_pr, inf_du)

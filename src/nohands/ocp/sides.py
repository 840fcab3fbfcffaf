"""The reference's turn objective solved without its kink: the sides loop.

Under ``thesis-2025`` the turn's tracking residual is the reference's ``y - y_path(x)``
(``ReferenceTurn``, docs/profiles.md item 8), whose slope in x is unbounded as x reaches
``k = s + r`` from below and zero beyond, and every optimum rides the line ``x = k`` at its
end: the exact Hessian does not converge on that kink. An exact-Hessian attempt of such a
problem (``applies``) therefore assigns each node a side of ``k`` and bounds it there
(before: ``x <= k`` with the arc's residual; beyond: ``x >= k`` with ``y - r``), which is
the same objective on each side, and between solves moves a node that is on its side's
bound where the other side is cheaper (an active set over the kink), until no node moves.
The first sides are the start's (beyond: ``x >= k`` or ``y >= r - MARGIN``). Each pass runs
IPOPT with the adaptive barrier update (``SIDES_OPTIONS``); with the monotone one two of the
seven free turns stall where the optimum rides the line ``x = k`` at the end, on which the
zero yaw rate makes the steer fall by ``1 + h v / c`` a node (c the trail), so that it
leaves the line only through IPOPT's bound relaxation. Evidence:
docs/profiles.md, "The reference's turn objective without its kink" (benchmarks/turn_kink.md).
"""
from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np

from nohands.ocp.paths import ReferenceTurn

__all__ = ["MARGIN", "ON_LINE", "PASSES", "SIDES_MAX_ITER", "SIDES_OPTIONS", "SidedTurn",
           "applies", "first_sides", "path_columns", "solve_sided"]

PASSES = 10  # solves of one attempt at most (the converged turns took 1-4)
SIDES_MAX_ITER = 1000  # a pass's iterations at most (converged ones took up to 999)
ON_LINE = 1e-5  # m: a node this near k is on its side's bound
MARGIN = 0.3  # m: a start's node this near y = r is first put beyond k
ROOT_FLOOR = 1e-9  # m: the arc's residual is taken no nearer to k than this
SIDES_OPTIONS = (("mu_strategy", "adaptive"),)  # IPOPT's, a pass' (the user's win)


class SidedTurn(ReferenceTurn):
    """The reference's residual with each node's side of ``k = s + r`` given by
    ``beyond``: ``y - r`` beyond, the arc's (x at most ``k``) before."""

    def __init__(self, section: float, radius: float, beyond: np.ndarray) -> None:
        super().__init__(section, radius)
        self.beyond = np.asarray(beyond, dtype=bool)

    def _arc(self, x):
        x = np.minimum(np.asarray(x, dtype=float), self.s + self.r)
        # at most ROOT_FLOOR short of k: slope and curvature stay finite where IPOPT's bound
        # relaxation puts a node before k a hair past it
        root = np.sqrt(np.maximum(self.r**2 - (x - self.s)**2, 2 * self.r * ROOT_FLOOR))
        return x, (x >= self.s) & ~self.beyond, root

    def y(self, x):
        x, on, root = self._arc(x)
        return np.where(self.beyond, self.r, np.where(on, self.r - root, 0.0))


def applies(problem) -> bool:
    """Whether ``problem``'s exact-Hessian attempts run the sides loop: the exact backend
    with the reference's turn residual."""
    return problem.solver.backend == "exact" and type(problem.cost.path) is ReferenceTurn


def path_columns(problem) -> tuple[slice, slice]:
    """The rear contact's x and y in ``problem``'s free vector."""
    nodes, names = problem.nodes, problem.state_names
    return tuple(slice(names.index(n) * nodes, (names.index(n) + 1) * nodes)
                 for n in ("x", "y"))


def first_sides(problem, free: np.ndarray, margin: float = MARGIN) -> np.ndarray:
    """A start's sides: beyond where ``x >= k`` or ``y >= r - margin``."""
    x_of, y_of = path_columns(problem)
    path = problem.cost.path
    return (free[x_of] >= path.s + path.r) | (free[y_of] >= path.r - margin)


@contextlib.contextmanager
def _posed(problem, beyond: np.ndarray, options=()):
    """``problem`` with each node bounded to its side and the sided residual, inside the
    block (its own NLP and residual again after it); IPOPT's ``options`` over
    ``SIDES_OPTIONS``."""
    path, nlp = problem.cost.path, problem.nlp
    k, (x_of, _) = path.s + path.r, path_columns(problem)
    lower, upper = (b.copy() for b in (nlp.lower_bound, nlp.upper_bound))
    lower[x_of] = np.where(beyond, np.maximum(lower[x_of], k), lower[x_of])
    upper[x_of] = np.where(beyond, upper[x_of], np.minimum(upper[x_of], k))
    problem.cost.use_path(SidedTurn(path.s, path.r, beyond))
    problem.nlp = problem.bounded_nlp(lower, upper, (*SIDES_OPTIONS, *options))
    try:
        yield
    finally:
        problem.nlp = nlp
        problem.cost.use_path(path)


def solve_sided(problem, guess: np.ndarray, weights: dict[str, float], solve_once,
                warm=None, beyond: np.ndarray | None = None, options=()):
    """The sides loop from ``guess`` and its sides ``beyond`` (default ``first_sides``):
    ``solve_once(problem, free, weights, warm)`` runs IPOPT once and gives an ``Attempt``;
    each pass with IPOPT's ``options`` over ``SIDES_OPTIONS``.
    The last pass' attempt with the passes' iterations and time summed, its objective the
    reference's own at the point, and ``sides`` its record: each pass' nodes beyond, status,
    iterations, time, objective with the sided residual and nodes moved; the last sides
    (the last pass', ``beyond_nodes``) and how many nodes ride the line x = k."""
    path = problem.cost.path
    k, r, (x_of, y_of) = path.s + path.r, path.r, path_columns(problem)
    free = np.asarray(guess, dtype=float)
    beyond, passes = first_sides(problem, free) if beyond is None else beyond, []
    for _ in range(PASSES):
        start = free.copy()
        start[x_of] = np.where(beyond, np.maximum(start[x_of], k), np.minimum(start[x_of], k))
        posed = beyond
        with _posed(problem, posed, options):
            found = solve_once(problem, start, weights, warm)
            sided = problem.objective(found.free, weights)
        free, x, y = found.free, found.free[x_of], found.free[y_of]
        near = np.abs(x - k) < ON_LINE
        move = (beyond & near & (y < r)) | (~beyond & near & (y > r))
        passes.append({"beyond": int(beyond.sum()), "status": found.status,
                       "iterations": found.iterations, "solve_s": found.solve_s,
                       "objective": sided, "moved": int(move.sum())})
        if not found.converged or found.interrupted or not move.any():
            break
        beyond, warm = beyond ^ move, None
    return replace(found, iterations=sum(p["iterations"] for p in passes),
                   solve_s=sum(p["solve_s"] for p in passes),
                   objective=problem.objective(free, weights),
                   sides={"passes": len(passes), "steps": passes,
                          "beyond_nodes": np.flatnonzero(posed).tolist(),
                          "on_line": int(near.sum())})

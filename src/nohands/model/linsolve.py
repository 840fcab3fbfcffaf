"""Cramer's rule block by block: the velocity constraints' solve for the dependent speeds.

Kane's method solves the velocity constraints ``A u_dep = b`` for the dependent speeds. With
the legs on the pedals ``A`` is 12 x 12 (the bicycle's five dependent speeds, the CombiJoint's
slide, three per leg), but block-triangular: the tyres' constraints involve only the
bicycle's speeds, each foot's only its own leg's and the seat's slide. Cramer's rule on the
whole matrix (SymPy's ``"CRAMER"``) multiplies every block's determinant into every
solution; here the diagonal blocks (the strong components of ``A``'s sparsity pattern, found
after a maximum matching) are solved in dependency order with Cramer's rule each, the
solved unknowns substituted into the later blocks' right-hand sides. The result is the same
solution, with one division per block.
"""
from __future__ import annotations

import numpy as np
import sympy as sm
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_bipartite_matching

__all__ = ["block_cramer", "blocks"]


def blocks(matrix: sm.Matrix) -> list[tuple[list[int], list[int]]]:
    """(rows, columns) of the diagonal blocks of a block-triangular permutation of the square
    ``matrix``, each block needing only the unknowns of the blocks before it."""
    n = matrix.shape[0]
    pattern = np.array([[int(matrix[i, j] != 0) for j in range(n)] for i in range(n)])
    match = maximum_bipartite_matching(csr_matrix(pattern), perm_type="column")
    if (match < 0).any():
        raise ValueError("the constraint matrix is structurally singular")
    needs = pattern[:, match]  # row i needs the unknown of row k when needs[i, k]
    count, labels = connected_components(csr_matrix(needs), directed=True,
                                         connection="strong")
    groups = [list(np.flatnonzero(labels == c)) for c in range(count)]
    order: list[int] = []
    while len(order) < count:
        for c, rows in enumerate(groups):
            deps = {int(labels[k]) for i in rows for k in np.flatnonzero(needs[i])} - {c}
            if c not in order and deps <= set(order):
                order.append(c)
    return [([int(i) for i in groups[c]], [int(match[i]) for i in groups[c]]) for c in order]


def block_cramer(matrix: sm.Matrix, rhs: sm.Matrix) -> sm.Matrix:
    """The solution ``x`` of ``matrix x = rhs`` (a ``constraint_solver`` for KanesMethod)."""
    matrix, rhs = sm.Matrix(matrix), sm.Matrix(rhs)
    columns = list(range(rhs.shape[1]))
    x = sm.zeros(matrix.shape[1], rhs.shape[1])
    solved: list[int] = []
    for rows, cols in blocks(matrix):
        right = rhs.extract(rows, columns)
        if solved:
            right -= matrix.extract(rows, solved) * x.extract(solved, columns)
        block = matrix.extract(rows, cols)
        part = right / block[0, 0] if len(rows) == 1 else block.solve(right, method="CRAMER")
        for k, col in enumerate(cols):
            x[col, :] = part[k, :]
        solved += cols
    return x

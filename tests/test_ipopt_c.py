"""IPOPT through its C interface (nohands.ocp.ipopt_c) against cyipopt on the same problem:
Hock and Schittkowski's problem 71 (IPOPT's own example), its optimum 17.0140173."""
from __future__ import annotations

import numpy as np
import pytest

from nohands.ocp.ipopt import cyipopt_wrapper
from nohands.ocp.ipopt_c import IpoptNLP

ROWS, COLS = np.tril_indices(4)


class HS071:
    """min x0 x3 (x0 + x1 + x2) + x2  s.t.  x0 x1 x2 x3 >= 25,  sum x^2 = 40,  1 <= x <= 5."""

    def objective(self, x):
        return x[0] * x[3] * np.sum(x[0:3]) + x[2]

    def gradient(self, x):
        return np.array([x[0] * x[3] + x[3] * np.sum(x[0:3]), x[0] * x[3],
                         x[0] * x[3] + 1.0, x[0] * np.sum(x[0:3])])

    def constraints(self, x):
        return np.array([np.prod(x), np.dot(x, x)])

    def jacobianstructure(self):
        return np.repeat([0, 1], 4), np.tile(np.arange(4), 2)

    def jacobian(self, x):
        return np.concatenate([np.prod(x) / x, 2 * x])

    def hessianstructure(self):
        return ROWS, COLS

    def hessian(self, x, lagrange, obj_factor):
        h = np.zeros((4, 4))
        h[0, 0] = 2 * x[3]
        h[1, 0] = h[2, 0] = x[3]
        h[3, 0] = 2 * x[0] + x[1] + x[2]
        h[3, 1] = h[3, 2] = x[0]
        h *= obj_factor
        product = np.prod(x)
        for i in range(4):
            for j in range(i):
                h[i, j] += lagrange[0] * product / (x[i] * x[j])
            h[i, i] += 2 * lagrange[1]
        return h[ROWS, COLS]

    def intermediate(self, *args):
        self.iterations = args[1]
        return True


BOUNDS = dict(n=4, m=2, lb=[1.0] * 4, ub=[5.0] * 4, cl=[25.0, 40.0], cu=[2e19, 40.0])
START = np.array([1.0, 5.0, 5.0, 1.0])


class ThroughC(HS071, IpoptNLP):
    def __init__(self):
        IpoptNLP.__init__(self, **BOUNDS)


class ThroughCyipopt(HS071, cyipopt_wrapper().Problem):
    def __init__(self):
        cyipopt_wrapper().Problem.__init__(self, **BOUNDS)


def _solve(nlp, **warm):
    for key, value in (("print_level", 0), ("sb", "yes"), ("tol", 1e-10)):
        nlp.add_option(key, value)
    return nlp.solve(START, **warm)


def test_same_solve_as_cyipopt():
    ours, theirs = ThroughC(), ThroughCyipopt()
    x, info = _solve(ours)
    x_ref, info_ref = _solve(theirs)
    assert info["status"] == 0 and info["obj_val"] == pytest.approx(17.0140173, abs=1e-6)
    assert ours.iterations == theirs.iterations
    assert np.array_equal(x, x_ref) and info["obj_val"] == info_ref["obj_val"]
    for key in ("g", "mult_g", "mult_x_L", "mult_x_U", "status", "status_msg"):
        assert np.array_equal(info[key], info_ref[key]), key
    warm = dict(lagrange=info["mult_g"], zl=info["mult_x_L"], zu=info["mult_x_U"])
    ours.add_option("warm_start_init_point", "yes")
    theirs.add_option("warm_start_init_point", "yes")
    assert np.array_equal(_solve(ours, **warm)[0], _solve(theirs, **warm)[0])


def test_rejected_option_and_a_failing_callback():
    nlp = ThroughC()
    with pytest.raises(TypeError, match="rejects the option no_such_option"):
        nlp.add_option("no_such_option", 1)
    with pytest.raises(TypeError, match="rejects the option tol"):
        nlp.add_option("tol", "tight")
    with pytest.raises(TypeError, match="rejects the option print_level"):
        nlp.add_option("print_level", True)
    nlp.add_option("max_iter", np.int64(50))  # NumPy's numbers as Python's
    nlp.add_option("tol", np.float64(1e-9))

    def fails(x, lagrange, obj_factor):
        raise ZeroDivisionError("in the Hessian")

    nlp.hessian = fails
    with pytest.raises(ZeroDivisionError, match="in the Hessian"):
        _solve(nlp)
    del nlp.hessian  # the class' again: the next solve is clean
    assert _solve(nlp)[1]["status"] == 0


def test_wrong_sizes_are_refused():
    with pytest.raises(ValueError, match="bounds of 4 variables and 2 constraints"):
        IpoptNLP.__init__(ThroughC.__new__(ThroughC), **{**BOUNDS, "cl": [25.0]})
    with pytest.raises(ValueError, match="a start of 4 values"):
        ThroughC().solve(START[:3])


def test_intermediate_stops_the_solve():
    nlp = ThroughC()
    nlp.intermediate = lambda alg_mod, iteration, *rest: iteration < 2
    info = _solve(nlp)[1]
    assert info["status"] == 5  # User_Requested_Stop
    assert b"intermediate_callback" in info["status_msg"] and b"returned false" in info[
        "status_msg"]

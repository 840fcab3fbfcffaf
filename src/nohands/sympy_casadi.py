"""SymPy expressions as CasADi SX: each distinct subexpression translated once.

SymPy's own route (``lambdify`` with ``cse=True``) walks the expression tree without
memory and runs SymPy's common-subexpression search: 7.5 s for the Single-Pin EoM, 17.5 s for
the Triple-Combi simulator's equations. Walking the DAG once and leaving the sharing to
CasADi (``casadi.cse``) takes a fraction of a second for the same values (to rounding).
Used by the exact backend (``nohands.ocp.exact``) and the simulator
(``nohands.analysis.simulate``).
"""
from __future__ import annotations

import sympy as sm
from sympy.core.function import AppliedUndef

from nohands.errors import ComputationError

__all__ = ["to_casadi"]

_UNARY = {"sin": "sin", "cos": "cos", "tan": "tan", "exp": "exp", "log": "log", "Abs": "fabs",
          "sign": "sign", "asin": "asin", "acos": "acos", "atan": "atan"}


def to_casadi(expressions, leaves: dict):
    """CasADi SX of the SymPy ``expressions``, each distinct subexpression translated once
    (``leaves`` maps symbols and functions of time to SX); a symbol without a leaf or an
    operation CasADi lacks is a ComputationError."""
    import casadi as ca

    done = dict(leaves)
    for root in expressions:
        stack = [root]
        while stack:
            e = stack[-1]
            if e in done:
                stack.pop()
                continue
            if e.is_Symbol or isinstance(e, (sm.Derivative, AppliedUndef)):
                raise ComputationError(f"no value for {e} in the expressions to translate")
            number = e.is_Number or e.is_NumberSymbol
            pending = [] if number else [a for a in e.args if a not in done]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            args = [done[a] for a in e.args]
            if number:
                done[e] = float(e)
            elif e.is_Add:
                done[e] = sum(args[1:], args[0])
            elif e.is_Mul:
                product = args[0]
                for a in args[1:]:
                    product = product * a
                done[e] = product
            elif e.is_Pow:
                done[e] = _power(args[0], e.exp, args[1])
            elif type(e).__name__ in _UNARY:
                done[e] = getattr(ca, _UNARY[type(e).__name__])(args[0])
            elif type(e).__name__ == "atan2":
                done[e] = ca.atan2(*args)
            else:
                raise ComputationError(f"cannot translate {type(e).__name__} to CasADi")
    return [done[e] for e in expressions]


def _power(base, exponent, translated):
    """``base ** exponent`` in the cheapest CasADi form for the common SymPy exponents."""
    import casadi as ca

    if exponent == 2:
        return base * base
    if exponent == -1:
        return 1 / base
    if exponent == sm.S.Half:
        return ca.sqrt(base)
    if exponent == -sm.S.Half:
        return 1 / ca.sqrt(base)
    if exponent.is_Integer:
        return ca.constpow(base, int(exponent))
    return base ** translated

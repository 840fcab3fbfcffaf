"""Linear stability of upright, straight-ahead rolling: eigenvalues against speed.

The implicit equations of motion are linearised about the steady upright motion at speed v
(rear wheel rate -v/rR, every other independent speed zero, dependent coordinates and speeds
solved from the constraints). Derivatives are CasADi's (the equations translated from SymPy,
``nohands.analysis.simulate.casadi_equations``), exact to rounding. The dependent coordinates and
speeds are eliminated through the linearised constraints, leaving ``dx/dt = A(v) x`` in the
independent coordinates and speeds; states that decouple (ignorable coordinates such as the
contact position, yaw and wheel angles, and the conserved forward speed) are removed.

Weave speed: the lowest speed at which an oscillatory mode becomes stable as speed grows.
Capsize speed: the lowest speed at which a real (non-oscillatory) mode becomes unstable.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from nohands.analysis.configuration import Constraints
from nohands.analysis.simulate import casadi_equations, constant_values
from nohands.errors import InputError
from nohands.spec import check_limit

__all__ = ["OSCILLATORY", "Linearization", "StabilityResult", "coupled_states",
           "eigenvalues_vs_speed", "name_modes", "stability"]

class Linearization:
    """State matrices ``A(v)`` of a model about upright rolling, for given parameter values.

    Inputs and known trajectories are zero. ``pitch_guess`` starts the solution of the
    holonomic constraints for the dependent coordinates (the upright pitch, lambda).
    """

    def __init__(self, model, values: dict, pitch_guess: float) -> None:
        self.model = model
        self.constraints = Constraints(model, values)
        self._jacobians = _jacobians(model)
        self._zero_r = np.zeros(len(model.inputs) + len(model.known))
        self._constants = constant_values(model, values)
        self._n = self.constraints.n
        self._q_dep, self._q_ind = self.constraints.q_dep, self.constraints.q_ind
        self._u_dep, self._u_ind = self.constraints.u_dep, self.constraints.u_ind
        self._pitch_guess = pitch_guess
        names, speed_names = list(model.coordinates), list(model.speeds)
        self.state_names = ([names[i] for i in self._q_ind] +
                            [speed_names[i] for i in self._u_ind])
        self._keep = None

    def operating_point(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and speeds of upright rolling at ``speed`` (m/s)."""
        return self.constraints.upright(speed, self._pitch_guess)

    def full_matrix(self, speed: float) -> np.ndarray:
        """``A`` in all independent coordinates and speeds (``state_names``)."""
        return self.state_space(speed)[0]

    def state_space(self, speed: float, known: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``A`` and ``B`` of ``dx/dt = A x + B r`` in all independent coordinates and speeds
        (``state_names``), ``r`` the model's inputs in model order, then, if ``known``, its
        known trajectories (e.g. a lateral force)."""
        q, u = self.operating_point(speed)
        dyn_q, dyn_u, dyn_ud, dyn_r, vel_q, vel_u, hol_q = (
            m.full() for m in self._jacobians(q, u, np.zeros(self._n), self._zero_r,
                                              self._constants))
        qi, qd, ui, ud = self._q_ind, self._q_dep, self._u_ind, self._u_dep
        # dq = Tq dq_ind (holonomic); du = Su du_ind + Sq dq (velocity constraints)
        tq = np.zeros((self._n, len(qi)))
        tq[qi] = np.eye(len(qi))
        tq[qd] = -np.linalg.solve(hol_q[:, qd], hol_q[:, qi])
        solve_dep = np.linalg.inv(vel_u[:, ud])
        su = np.zeros((self._n, len(ui)))
        su[ui] = np.eye(len(ui))
        su[ud] = -solve_dep @ vel_u[:, ui]
        sq = np.zeros((self._n, self._n))
        sq[ud] = -solve_dep @ vel_q
        speed_of_q, coupling_q = su[qi], (sq @ tq)[qi]  # dq_ind/dt = these @ (du_ind, dq_ind)
        mass = dyn_ud @ su
        force_q = dyn_q @ tq + dyn_u @ sq @ tq + dyn_ud @ sq @ tq @ coupling_q
        force_u = dyn_u @ su + dyn_ud @ sq @ tq @ speed_of_q
        a = np.block([[coupling_q, speed_of_q],
                      [-np.linalg.solve(mass, force_q), -np.linalg.solve(mass, force_u)]])
        inputs = dyn_r if known else dyn_r[:, :len(self.model.inputs)]
        b = np.vstack([np.zeros((len(qi), inputs.shape[1])), -np.linalg.solve(mass, inputs)])
        return a, b

    def matrix(self, speed: float) -> np.ndarray:
        """``A`` without the decoupled states (see ``states``)."""
        if self._keep is None:
            self._keep = coupled_states(self.full_matrix(5.0))
        full = self.full_matrix(speed)
        return full[np.ix_(self._keep, self._keep)]

    @property
    def states(self) -> list[str]:
        """Names of the states of ``matrix``."""
        if self._keep is None:
            self.matrix(5.0)
        return [self.state_names[i] for i in self._keep]

    def eigenvalues(self, speed: float) -> np.ndarray:
        """Eigenvalues at ``speed`` (m/s)."""
        return np.linalg.eigvals(self.matrix(speed))


def _jacobians(model):
    """CasADi function of (q, u, u', r, p), called with r = 0 (inputs and known trajectories
    zero; evaluated there rather than substituted, which took seconds): the Jacobians
    of Kane's equations in q, u, u' and r (inputs, then known trajectories), of the velocity
    constraints in q and u and of the holonomic constraints in q."""
    import casadi as ca

    e = casadi_equations(model)
    parts = [(e.dyn, e.q), (e.dyn, e.u), (e.dyn, e.ud), (e.dyn, e.r), (e.vel, e.q),
             (e.vel, e.u), (e.hol, e.q)]
    out = [ca.densify(ca.jacobian(f, x)) for f, x in parts]
    return ca.Function("linearisation", [e.q, e.u, e.ud, e.r, e.p], out)


def coupled_states(a: np.ndarray) -> list[int]:
    """Indices left after repeatedly removing states nothing depends on or that are constant."""
    keep = list(range(a.shape[0]))
    tol = 1e-9 * max(1.0, float(np.max(np.abs(a))))
    changed = True
    while changed:
        changed = False
        sub = a[np.ix_(keep, keep)]
        for pos, idx in enumerate(keep):
            if np.all(np.abs(sub[:, pos]) < tol) or np.all(np.abs(sub[pos, :]) < tol):
                keep.remove(idx)
                changed = True
                break
    return keep


@dataclass
class StabilityResult:
    """Eigenvalues against speed, with weave and capsize speeds and the stable band(s)."""

    speeds: np.ndarray
    eigenvalues: np.ndarray  # (n_speeds, n_modes), modes tracked continuously
    states: list[str]
    weave_speed: float | None
    capsize_speed: float | None
    stable_speeds: list[tuple[float, float]] = field(default_factory=list)
    labels: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (speeds in m/s, eigenvalues as [re, im] pairs)."""
        return {
            **self.labels,
            "speeds": self.speeds.tolist(),
            "eigenvalues": [[[z.real, z.imag] for z in row] for row in self.eigenvalues],
            "states": self.states,
            "weave_speed": self.weave_speed,
            "capsize_speed": self.capsize_speed,
            "stable_speeds": [list(band) for band in self.stable_speeds],
            "modes": {name: list(columns) for name, columns in self.modes.items()},
        }

    @property
    def modes(self) -> dict[str, tuple[int, ...]]:
        """The named modes as columns of ``eigenvalues`` (tracked across speeds, so through
        coalescence points): ``weave`` (the oscillatory pair that becomes stable at the weave
        speed, and the two real roots it is born from), ``capsize`` (the real mode crossing
        zero at the capsize speed), ``caster`` (the most negative real mode). See
        docs/guide.md ("Figures")."""
        return name_modes(self.speeds, self.eigenvalues, self.weave_speed, self.capsize_speed)

    def mode_values(self, name: str) -> np.ndarray:
        """The eigenvalues of mode ``name`` at each speed, (n_speeds, columns)."""
        modes = self.modes
        if name not in modes:
            raise InputError(f"no {name} mode here; named modes: {', '.join(modes) or 'none'}")
        return self.eigenvalues[:, list(modes[name])]

    def plot(self, ax=None):
        """Eigenvalues against speed with the modes named (``nohands.plots.plot_eigenvalues``);
        returns the matplotlib axes."""
        from nohands.plots import plot_eigenvalues

        return plot_eigenvalues(self, ax=ax)


OSCILLATORY = 1e-9  # |imaginary part| [1/s] above which an eigenvalue is oscillatory


def _interval(speeds: np.ndarray, speed: float) -> int:
    """Index k of the speed interval [speeds[k], speeds[k + 1]] holding ``speed``."""
    return int(np.clip(np.searchsorted(speeds, speed) - 1, 0, len(speeds) - 2))


def name_modes(speeds, values, weave_speed: float | None, capsize_speed: float | None
               ) -> dict[str, tuple[int, ...]]:
    """Columns of the tracked eigenvalues ``values`` (n_speeds, n) that are the weave,
    capsize and caster modes (see ``StabilityResult.modes``); a mode not found is left out."""
    speeds, values = np.asarray(speeds, float), np.asarray(values)
    n, named = values.shape[1], {}

    def crossing(speed, oscillatory):
        k = _interval(speeds, speed)
        a, b = values[k], values[k + 1]
        kind = (np.abs(a.imag) > OSCILLATORY) & (np.abs(b.imag) > OSCILLATORY)
        if not oscillatory:
            kind = ~kind
        found = [j for j in range(n) if kind[j] and np.sign(a[j].real) != np.sign(b[j].real)
                 and (b[j].real < 0) == oscillatory and not any(j in c for c in named.values())]
        return min(found, key=lambda j: abs(a[j].real) + abs(b[j].real), default=None), k

    if weave_speed is not None:
        j, k = crossing(weave_speed, True)
        if j is not None:
            partner = [i for i in range(n) if i != j]
            mate = min(partner, key=lambda i: abs(values[k + 1, i] - np.conj(values[k + 1, j])))
            named["weave"] = (j, mate)
    if capsize_speed is not None:
        j, _ = crossing(capsize_speed, False)
        if j is not None:
            named["capsize"] = (j,)
    rest = [j for j in range(n) if not any(j in c for c in named.values())
            and abs(values[-1, j].imag) <= OSCILLATORY]
    if rest:
        named["caster"] = (min(rest, key=lambda j: values[-1, j].real),)
    return named


def _track(rows: list[np.ndarray]) -> np.ndarray:
    """Order each row's eigenvalues to continue the previous rows' (assignment by distance to
    the linear extrapolation of the last two rows, so real roots that cross keep their
    identity; at a coalescence the two merging roots become the complex pair)."""
    tracked = [np.asarray(rows[0])]
    for row in rows[1:]:
        prev = tracked[-1]
        if len(tracked) > 1:
            predicted = 2 * prev - tracked[-2]
            # a pair just born from a coalescence: predict from its last point only
            born = (np.abs(tracked[-2].imag) < 1e-9) != (np.abs(prev.imag) < 1e-9)
            predicted = np.where(born, prev, predicted)
        else:
            predicted = prev
        cost = np.abs(predicted[:, None] - np.asarray(row)[None, :])
        _, cols = linear_sum_assignment(cost)
        tracked.append(np.asarray(row)[cols])
    return np.array(tracked)


def eigenvalues_vs_speed(linearization: Linearization, speeds, labels: dict | None = None
                         ) -> StabilityResult:
    """Eigenvalues at ``speeds`` (m/s), weave and capsize speeds and stable speed bands."""
    speeds = np.asarray(speeds, dtype=float)
    values = _track([linearization.eigenvalues(v) for v in speeds])
    crossings = []  # (speed, kind, becomes_stable)
    for k in range(len(speeds) - 1):
        for j in range(values.shape[1]):
            a, b = values[k, j], values[k + 1, j]
            if np.sign(a.real) == np.sign(b.real) or a.real == 0.0:
                continue
            oscillatory = abs(a.imag) > 1e-9 and abs(b.imag) > 1e-9

            def real_part(v, a=a, b=b, lo=speeds[k], hi=speeds[k + 1]):
                guess = a + (b - a) * (v - lo) / (hi - lo)
                eig = linearization.eigenvalues(v)
                return eig[np.argmin(np.abs(eig - guess))].real

            speed = brentq(real_part, speeds[k], speeds[k + 1], xtol=1e-13, rtol=1e-15)
            crossings.append((speed, "oscillatory" if oscillatory else "real", b.real < 0))
    weave = min((s for s, kind, stable in crossings if kind == "oscillatory" and stable),
                default=None)
    capsize = min((s for s, kind, stable in crossings if kind == "real" and not stable),
                  default=None)
    return StabilityResult(speeds, values, linearization.states, weave, capsize,
                           _stable_bands(linearization, speeds, crossings), labels or {})


def _stable_bands(linearization: Linearization, speeds: np.ndarray, crossings: list
                  ) -> list[tuple[float, float]]:
    edges = sorted({float(speeds[0]), float(speeds[-1]), *(c[0] for c in crossings)})
    bands: list[list[float]] = []
    for lo, hi in pairwise(edges):
        if np.max(linearization.eigenvalues((lo + hi) / 2).real) < 0:
            if bands and bands[-1][1] == lo:
                bands[-1][1] = hi
            else:
                bands.append([lo, hi])
    return [tuple(b) for b in bands]


def _speeds(speeds) -> np.ndarray:
    """``stability``'s speeds [m/s] checked: 0..10 in 0.1 steps if None."""
    if speeds is None:
        return np.linspace(0.0, 10.0, 101)
    try:
        speeds = np.asarray(speeds, float)
    except (TypeError, ValueError):
        raise InputError(f"speeds must be numbers (m/s), got {speeds!r}") from None
    if speeds.ndim != 1 or speeds.size < 2 or not np.all(np.isfinite(speeds)) or np.any(
            speeds < 0):
        raise InputError("speeds must be at least two finite non-negative values (m/s)")
    check_limit("speeds", speeds.size, "the number of speeds")
    check_limit("speed", float(speeds.max()), "the largest speed")
    return speeds


def stability(model: str = "rigid", bicycle: str = "Browser", rider: str | None = "Jason",
              profile: str = "default", speeds=None, steer_stiffness: float = 0.0,
              steer_damping: float = 0.0, set: dict | None = None) -> StabilityResult:
    """Eigenvalues against speed for a named model (``rigid`` welds every rider joint).

    ``rider=None`` is the bicycle alone (with ``model="rigid"``); ``speeds`` in m/s default
    to 0..10 in 0.1 steps. The steer spring rate follows the profile's sign convention.
    ``set`` overrides bicycle and rider parameters {name: SI value} (docs/guide.md, "Design
    studies").
    """
    from nohands.config import ModelSpec, parse_model
    from nohands.model.build import build_model
    from nohands.parameters import load_parameters
    from nohands.progress import eom_first_build, get_logger, model_cached

    if rider is None and model != "rigid":
        raise InputError(f"model {model!r} needs a rider; use --model rigid with --rider none")
    speeds = _speeds(speeds)
    check_limit("spring", steer_stiffness, "the steer stiffness")
    check_limit("damping", steer_damping, "the steer damping")
    spec = ModelSpec(rider=None if rider is None else parse_model(model))
    parameters = load_parameters(bicycle, rider, profile, spec.rider,
                                 overrides=set).with_steer_spring(steer_stiffness,
                                                                  steer_damping)
    if not model_cached(spec):  # progress (the nohands logger; quiet unless configured)
        get_logger("stability").info(eom_first_build(spec))
    built = build_model(spec)
    linearization = Linearization(built, built.values(parameters),
                                  parameters.benchmark["lam"])
    labels = {"model": spec.name, "bicycle": bicycle, "rider": rider, "profile": profile,
              "steer_stiffness": steer_stiffness}
    if parameters.overrides:
        labels["set"] = dict(parameters.overrides)
    return eigenvalues_vs_speed(linearization, np.sort(speeds), labels)

"""The ``lifted`` start: a nested simpler model's optimum as the guess of a richer model.

A rider model nests a simpler one when one of its joints is replaced by that joint's special
case, derived from the joint registry (``nohands.components``): the special case of a joint
is the joint registered at the same place whose degrees of freedom are a proper subset of its
own (by name), the largest such (spherical torso -> pin torso, combi seat -> pin seat, any pin
-> weld). Which joint is replaced: first a joint whose special case keeps a joint there (a
generalised joint made plain again: spherical -> pin, combi -> pin), else the most distal
joint is welded (neck, then torso, then seat: one pendulum segment fewer). So Triple-Pin
nests Double-Pin, Double-Pin nests Single-Pin, Double-Combi nests Double-Pin, Single-Combi
nests Single-Pin and ``seat=pin,torso=spherical,neck=weld`` nests Double-Pin. The nested
model must still have a joint torque (a hands-free rider): Single-Pin and Single-Torso nest
nothing (welding their only joint leaves the rigid rider, which cannot steer hands-free), nor
does the rigid rider.

The nested model is solved with the same task, subject, solver and objective weights (no
calibration: the lifted start runs at the start's weights), by its own default strategy
(recursively: it may be lifted from its own nested model; as the automatic rescue of a solve
whose plain starts failed, without the limited-memory fallback, so a nested model that fails
too costs exact-Hessian iterations only and gives no lifted start), in-process; its optimum
is kept in
a per-process cache keyed by the nested run spec, so a sweep or a re-run in the same process
solves it once. The optimum is mapped onto the richer model by variable name (the shared
variables as they are, the richer joint's extra coordinates, rates and torques zero), as the
``previous`` guess does. See docs/tasks.md ("Initial guesses").
"""
from __future__ import annotations

import dataclasses
import json
from collections import OrderedDict
from dataclasses import dataclass, field

from nohands.components import PLACES, joint_declaration, joint_kinds
from nohands.config import RiderSpec
from nohands.errors import InputError
from nohands.ocp.guess import Trajectory

__all__ = ["NestedOptimum", "cached_optimum", "clear_cache", "nested_model", "nested_spec",
           "nesting", "no_nested_model", "require_nested", "special_case"]

DISTAL_FIRST = ("neck", "torso", "seat")  # the order joints are welded in
CACHE_SIZE = 32  # nested optima kept per process


def _dof_names(place: str, kind: str) -> frozenset[str]:
    return frozenset(dof.name for dof in joint_declaration(place, kind).dofs)


def special_case(place: str, kind: str) -> str | None:
    """The registered joint at ``place`` that ``kind`` reduces to: the one whose dofs are the
    largest proper subset of ``kind``'s (by name); None for a joint without dofs (a weld)."""
    own = _dof_names(place, kind)
    subsets = [(len(_dof_names(place, other)), other) for other in joint_kinds(place)
               if other != kind and _dof_names(place, other) < own]
    if not subsets:
        return None
    largest = max(size for size, _ in subsets)
    return next(other for size, other in subsets if size == largest)  # registry order


def nested_model(rider: RiderSpec) -> RiderSpec | None:
    """The simpler model ``rider`` nests (module docstring), or None."""
    plain, welded = [], []
    for place in DISTAL_FIRST:
        kind = getattr(rider, place)
        simpler = special_case(place, kind)
        if simpler is None:
            continue
        target = plain if joint_declaration(place, simpler).dofs else welded
        target.append(dataclasses.replace(rider, **{place: simpler}))
    return next((layout for layout in plain + welded if layout.actuated), None)


def no_nested_model(rider: RiderSpec) -> str:
    """Why ``rider`` has no nested model (the InputError's text)."""
    return (f"model {rider.name!r} has no nested simpler model to lift from (replacing a joint "
            "by its special case leaves no joint torque); choose another guess")


def nesting(riders=None) -> dict[str, str | None]:
    """Model name to the name of the model it nests (None: none), for ``riders`` (default:
    every layout of the thesis names and every registered joint at each place)."""
    if riders is None:
        from itertools import product

        riders = [RiderSpec(*joints) for joints in product(*(joint_kinds(p) for p in PLACES))]
    found = {}
    for rider in riders:
        nested = nested_model(rider)
        found[rider.name] = None if nested is None else nested.name
    return found


@dataclass(frozen=True)
class NestedOptimum(Trajectory):
    """The nested model's best attempt on the task's grid (what the lifted guess resamples)
    and a summary for the record."""

    model: str
    summary: dict = field(default_factory=dict)
    interrupted: bool = False


def nested_spec(spec, layout: RiderSpec):
    """``spec`` (a RunSpec) for the nested rider ``layout``: same task, subject, solver and
    objective weights; the default guess, no calibration, no previous run."""
    from nohands.ocp.guess import default_guess

    options = {k: v for k, v in spec.options if k not in ("rms", "guess", "previous")}
    options["model"] = layout.name
    return dataclasses.replace(
        spec, model=dataclasses.replace(spec.model, rider=layout),
        objective=dataclasses.replace(spec.objective, target_rms=None),
        solver=dataclasses.replace(spec.solver, guess=default_guess(layout, spec.task.nodes)),
        previous=None,
        options=tuple(sorted(options.items())))


_CACHE: OrderedDict[str, NestedOptimum] = OrderedDict()


def _key(spec) -> str:
    """What decides the nested solve's answer (not the options it was given as)."""
    data = {k: v for k, v in spec.to_dict().items() if k != "options"}
    return json.dumps(data, sort_keys=True, default=repr)


def cached_optimum(spec, solve, fallback: bool = True) -> tuple[NestedOptimum, bool]:
    """The nested optimum of ``spec`` (solved with or without the limited-memory
    ``fallback``) from the cache, else ``solve(spec)`` (kept unless interrupted); and
    whether it came from the cache. A converged optimum serves both (the fallback runs only
    when the exact Hessian failed), as does an unconverged one with the fallback for a
    request without it."""
    key, other = (f"{flag}:{_key(spec)}" for flag in (fallback, not fallback))
    for candidate in (key, other):
        found = _CACHE.get(candidate)
        if found is not None and (candidate == key or found.summary.get("converged") or
                                  not fallback):
            _CACHE.move_to_end(candidate)
            return found, True
    found = solve(spec)
    if not found.interrupted:
        _CACHE[key] = found
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return found, False


def clear_cache() -> None:
    """Forget the nested optima solved in this process."""
    _CACHE.clear()


def require_nested(rider: RiderSpec | None) -> RiderSpec:
    """The nested model of ``rider``, or an InputError saying there is none."""
    nested = None if rider is None else nested_model(rider)
    if nested is None:
        raise InputError(no_nested_model(rider) if rider is not None else
                         "the lifted guess needs a rider model")
    return nested

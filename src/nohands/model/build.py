"""Assemble a bicycle-rider model from a ModelSpec and form its equations of motion.

The result, a ``Model``, holds named coordinates, speeds, inputs and known trajectories and the
implicit equations in the form opty takes: kinematical equations, Kane's ``fr + fr*`` for the
independent speeds (SymPy's ``KanesMethod``, Cramer's rule for the dependent speeds), the
holonomic constraints at configuration level and the non-holonomic constraints (written in the
speeds). It does not depend on numbers: ``Model.values(parameters)`` gives them.

``Model.variables`` is the table of the model's variables (coordinates, speeds, inputs, known
trajectories: name, unit, description, owning component, default bounds and final value),
made from the components' own declarations; ``Model.constant_table`` describes the constants.

Built models are cached on disk by a content hash of the spec, the library versions and the
source of this package's model modules and of every module defining a registered component
(so a joint registered at run time gets its own entries); a corrupted entry is rebuilt. A
model's equations stay pickled until first used (``EQUATIONS``): a solve from cached code
needs its names and tables alone, and unpickling the equations takes a third of a second.

The named models (``MODEL_NAMES``, lumped legs) are shipped with the package, derived
(``SHIPPED``, written by ``scripts/ship_models.py``, compressed): an empty cache takes its entry
from there when its key matches, and derives it otherwise (any change to the key's inputs).
"""
from __future__ import annotations

import inspect
import lzma
import pickle
import time
from dataclasses import asdict, dataclass, field
from importlib.metadata import version
from pathlib import Path

import sympy as sm

from nohands.components import Constant, Variable, joint_sources
from nohands.config import ModelSpec
from nohands.data import cache_dir
from nohands.files import atomic_write, content_key, is_sealed, locked, seal, source_digest

__all__ = ["Constant", "Model", "Variable", "build_model", "model_cache_key"]

CACHE_FORMAT = 2
SHIPPED = Path(__file__).with_name("shipped")  # {key}.pkl.xz of the named models
# sympy.physics.mechanics' time symbol (dynamicsymbols._t, the same object), named here so
# that a solve from the cache does not import sympy.physics (0.4 s)
TIME = sm.Symbol("t")
EQUATIONS = ("kinematical", "dynamical", "holonomic", "nonholonomic")  # unpickled when used


@dataclass(frozen=True, eq=False)
class Model:
    """A symbolic bicycle-rider model: named symbols and implicit equations of motion."""

    spec: ModelSpec
    coordinates: dict[str, sm.Function]
    speeds: dict[str, sm.Function]
    inputs: dict[str, sm.Function]
    known: dict[str, sm.Function]
    constants: tuple[sm.Symbol, ...]
    dependent_coordinates: tuple[str, ...]
    dependent_speeds: tuple[str, ...]
    kinematical: sm.ImmutableMatrix
    dynamical: sm.ImmutableMatrix
    holonomic: sm.ImmutableMatrix
    nonholonomic: sm.ImmutableMatrix
    build_seconds: float = 0.0
    from_cache: bool = field(default=False, compare=False)
    variables: tuple[Variable, ...] = ()
    constant_table: tuple[Constant, ...] = ()

    def __getstate__(self) -> dict:
        """The fields, the equations pickled on their own (``__getattr__`` unpickles them)."""
        state = dict(self.__dict__)
        if "_equations" not in state:  # else still pickled
            state["_equations"] = pickle.dumps(tuple(state.pop(name) for name in EQUATIONS),
                                               protocol=pickle.HIGHEST_PROTOCOL)
        return state

    def __getattr__(self, name: str):
        """The equations, unpickled on first use."""
        if name in EQUATIONS and "_equations" in self.__dict__:
            self.__dict__.update(zip(EQUATIONS, pickle.loads(self.__dict__.pop("_equations")),
                                     strict=True))
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def variable(self, name: str) -> Variable:
        """The variable called ``name``."""
        for variable in self.variables:
            if variable.name == name:
                return variable
        raise KeyError(f"model {self.spec.name!r} has no variable {name!r}")

    def variables_of(self, kind: str | None = None, owner: str | None = None
                     ) -> tuple[Variable, ...]:
        """The variables of ``kind`` and/or ``owner`` (all if neither is given)."""
        return tuple(v for v in self.variables if kind in (None, v.kind) and
                     owner in (None, v.owner))

    @property
    def input_rates(self) -> dict[str, str]:
        """Each input's rate: the speed whose product with it is its power."""
        return {v.name: v.rate for v in self.variables_of("input") if v.rate is not None}

    @property
    def states(self) -> tuple[sm.Function, ...]:
        """State vector: coordinates then speeds."""
        return (*self.coordinates.values(), *self.speeds.values())

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in state order."""
        return (*self.coordinates, *self.speeds)

    @property
    def eom(self) -> sm.ImmutableMatrix:
        """Implicit equations for collocation: as many as there are states."""
        return sm.ImmutableMatrix.vstack(self.kinematical, self.dynamical, self.holonomic,
                                         self.nonholonomic)

    @property
    def independent_speeds(self) -> tuple[str, ...]:
        """Names of the independent speeds."""
        return tuple(n for n in self.speeds if n not in self.dependent_speeds)

    def values(self, parameters) -> dict[sm.Symbol, float]:
        """Numeric value of every constant for ``parameters`` (a ``Parameters``)."""
        from nohands.model.values import constant_values

        return constant_values(self, parameters)


def model_cache_key(spec: ModelSpec) -> str:
    """Content hash of everything the symbolic model depends on."""
    sources = sorted({*Path(__file__).parent.glob("*.py"), Path(inspect.getfile(Constant)),
                      *joint_sources()})
    payload = {
        "format": CACHE_FORMAT,
        "spec": asdict(spec),
        "versions": {name: version(name) for name in ("sympy", "symbrim")},
        "source": source_digest(*sources),
    }
    return content_key(payload)


def build_model(spec: ModelSpec | None = None, cache: bool = True) -> Model:
    """Build (or load from the cache) the model described by ``spec``.

    A fresh build is returned as it is stored (through a pickle round trip, which puts SymPy's
    expressions in canonical form), so fresh and cached models are identical.
    """
    spec = spec if spec is not None else ModelSpec()
    path = cache_dir("models") / f"{model_cache_key(spec)}.pkl"
    if not cache:
        return pickle.loads(pickle.dumps(_build(spec), protocol=pickle.HIGHEST_PROTOCOL))
    with locked(path):
        if is_sealed(path):
            model = _load(path)
            if model is not None:
                return model
        shipped = _shipped(path.stem)
        data = shipped or pickle.dumps(_build(spec), protocol=pickle.HIGHEST_PROTOCOL)
        atomic_write(path, data)
        seal(path)
    model = pickle.loads(data)
    object.__setattr__(model, "from_cache", shipped is not None)  # shipped: not derived here
    return model


def _shipped(key: str) -> bytes | None:
    """The shipped model of this key (the pickle ``build_model`` writes), or None."""
    try:
        return lzma.decompress((SHIPPED / f"{key}.pkl.xz").read_bytes())
    except (OSError, lzma.LZMAError):  # none for this key, or damaged: derived instead
        return None


def _load(path: Path) -> Model | None:
    """The cached model, or None (and the entry removed) if it cannot be read."""
    try:
        with path.open("rb") as handle:
            model = pickle.load(handle)
        if not isinstance(model, Model):
            raise TypeError("not a Model")
    except Exception:  # any unreadable entry is rebuilt
        path.unlink(missing_ok=True)
        return None
    object.__setattr__(model, "from_cache", True)
    return model


def _build(spec: ModelSpec) -> Model:
    from nohands.model.assembly import assemble, describe
    from nohands.model.linsolve import block_cramer

    start = time.perf_counter()
    system, parts = assemble(spec)
    system.validate_system()
    # the legs' foot-on-pedal constraints make the velocity constraints' matrix 12 x 12 (block-
    # triangular): solved block by block it builds in about half the time (docs/models.md)
    pedalling = spec.rider is not None and spec.rider.legs == "pedalling"
    dynamical = system.form_eoms(constraint_solver=block_cramer if pedalling else "CRAMER")
    t = TIME
    qdot_to_u = {q.diff(t): u for q, u in zip(parts.q, parts.u, strict=True)}
    return Model(
        spec=spec,
        coordinates=dict(zip(parts.q_names, parts.q, strict=True)),
        speeds=dict(zip((f"{n}_rate" for n in parts.q_names), parts.u, strict=True)),
        inputs=parts.inputs,
        known=parts.known,
        constants=tuple(sorted(_constants(system, dynamical, parts.inputs, parts.known),
                               key=lambda s: s.name)),
        dependent_coordinates=tuple(parts.q_names[parts.q.index(q)] for q in system.q_dep),
        dependent_speeds=tuple(f"{parts.q_names[parts.u.index(u)]}_rate"
                               for u in system.u_dep),
        kinematical=sm.ImmutableMatrix([u - q.diff(t) for q, u in zip(parts.q, parts.u,
                                                                         strict=True)]),
        dynamical=sm.ImmutableMatrix(dynamical),
        holonomic=sm.ImmutableMatrix(system.holonomic_constraints),
        nonholonomic=sm.ImmutableMatrix(system.nonholonomic_constraints.xreplace(qdot_to_u)),
        build_seconds=time.perf_counter() - start,
        variables=_checked(describe(spec), parts),
        constant_table=_constant_table(parts.root, dynamical, system, parts),
    )


def _checked(variables: tuple[Variable, ...], parts) -> tuple[Variable, ...]:
    """The declared variables, checked against the assembled states and inputs."""
    names = {kind: [v.name for v in variables if v.kind == kind]
             for kind in ("coordinate", "speed", "input", "known")}
    expected = {"coordinate": parts.q_names, "speed": [f"{n}_rate" for n in parts.q_names],
                "input": list(parts.inputs), "known": list(parts.known)}
    if names != expected:
        raise RuntimeError(f"declared variables {names} differ from the model's {expected}")
    return variables


def _components(component):
    """``component`` and every submodel, connection and load group below it."""
    yield component
    for child in (*getattr(component, "submodels", ()), *getattr(component, "connections", ())):
        yield from _components(child)
    yield from getattr(component, "load_groups", ())


def _constant_table(root, dynamical, system, parts) -> tuple[Constant, ...]:
    """Name, description and unit (where a component declares it) of every constant."""
    descriptions, units = {}, {}
    for component in _components(root):
        for symbol, text in component.descriptions.items():
            descriptions.setdefault(getattr(symbol, "name", str(symbol)), text)
        for key, (_, unit) in getattr(component, "symbol_descriptions", {}).items():
            if key in component.symbols:
                units[component.symbols[key].name] = unit
    symbols = _constants(system, dynamical, parts.inputs, parts.known)
    return tuple(Constant(s.name, descriptions.get(s.name, ""), units.get(s.name, ""))
                 for s in sorted(symbols, key=lambda s: s.name))


def _constants(system, dynamical, inputs, known) -> set[sm.Symbol]:
    exprs = [dynamical, system.holonomic_constraints, system.nonholonomic_constraints]
    found = set().union(*(sm.ImmutableMatrix(e).free_symbols for e in exprs))
    return found - {TIME}

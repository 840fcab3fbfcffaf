"""Units at the edges; everything inside is SI.

The convention, stated once: the Python API, task files and study files take SI numbers
(speed in m/s, angles in rad, durations in s, lengths in m, stiffness in N m/rad); study files
may also give strings with units (``speed = ["12km/h", "14km/h"]``). The command line takes
explicit units (``14km/h``, ``3.9m/s``, ``30deg``, ``7.8s``, ``10cm``); a bare number there
is in the unit the flag's help states (``solve --speed`` km/h, everything else SI).

``quantity(text, kind)`` reads one quantity and returns it in SI; ``parse_quantity`` also
says which unit it read (or assumed). Errors are one-line ``InputError``\\ s.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from nohands.errors import InputError

__all__ = ["KINDS", "Quantity", "deg", "kind_of_unit", "kmh", "parse_quantity", "quantity",
           "to_deg", "to_kmh", "unit_names"]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class _Kind:
    """A kind of quantity: its SI unit, its units (spellings -> factor to SI, or a (factor,
    divisor) pair where the API divides, so that ``14km/h`` is ``kmh(14) = 14 / 3.6`` to the
    last bit; the first spelling of each is the one messages show), an article for messages
    and an example."""

    si: str
    units: tuple[tuple[tuple[str, ...], float | tuple[float, float]], ...]
    article: str
    example: str


KINDS: dict[str, _Kind] = {
    "speed": _Kind("m/s", ((("m/s",), 1.0), (("km/h", "kmh", "kph"), (1.0, 3.6))),
                   "a", "14km/h or 3.9m/s"),
    "angle": _Kind("rad", ((("rad", "radian", "radians"), 1.0),
                           (("deg", "degree", "degrees", "°"), _DEG)), "an", "30deg"),
    "angular rate": _Kind("rad/s", ((("rad/s",), 1.0), (("deg/s",), _DEG)), "an", "90deg/s"),
    "duration": _Kind("s", ((("s", "sec"), 1.0), (("min",), 60.0), (("ms",), 1e-3)),
                      "a", "7.8s"),
    "length": _Kind("m", ((("m",), 1.0), (("cm",), 0.01), (("mm",), 1e-3), (("km",), 1e3)),
                    "a", "0.10m or 10cm"),
    "stiffness": _Kind("N m/rad", ((("N m/rad", "Nm/rad"), 1.0),
                                   (("N m/deg", "Nm/deg"), 1.0 / _DEG)),
                       "a", "5N m/rad"),
    "torque": _Kind("N m", ((("N m", "Nm"), 1.0),), "a", "20N m"),
    "force": _Kind("N", ((("N",), 1.0),), "a", "50N"),
    "lean per slide": _Kind("rad/m", ((("rad/m",), 1.0), (("deg/cm",), _DEG / 0.01),
                                      (("deg/m",), _DEG)), "a", "6.98rad/m or 4deg/cm"),
}


def _key(unit: str) -> str:
    """A unit's spelling for lookup: no spaces, '*' or '.', lower case (``N m`` = ``Nm``)."""
    return re.sub(r"[\s*·.]", "", unit).lower()


_LOOKUP: dict[str, tuple[str, str, float]] = {}  # spelling -> kind, unit shown, factor
for _name, _kind in KINDS.items():
    for _spellings, _factor in _kind.units:
        for _spelling in _spellings:
            _LOOKUP[_key(_spelling)] = (_name, _spellings[0], _factor)

_NUMBER = re.compile(r"\s*(?P<number>[+-]?(?:inf(?:inity)?|nan|(?:\d+\.?\d*|\.\d+)"
                     r"(?:e[+-]?\d+)?))\s*(?P<unit>.*?)\s*", re.I)


@dataclass(frozen=True)
class Quantity:
    """A quantity read: ``value`` in SI, its ``kind`` (None: a bare number of no stated
    kind), the ``unit`` it was given or assumed in, ``number`` in that unit and whether the
    unit was ``assumed`` (a bare number)."""

    value: float
    kind: str | None
    unit: str
    number: float
    assumed: bool

    def __str__(self) -> str:
        given = f"{self.number:g} {self.unit}".rstrip()
        if self.kind is None or self.unit == KINDS[self.kind].si:
            return given
        return f"{given} = {self.value:.6g} {KINDS[self.kind].si}"


def unit_names(kind: str) -> str:
    """The units of ``kind`` as text: ``km/h or m/s``."""
    names = [spellings[0] for spellings, _ in KINDS[_require_kind(kind)].units]
    return " or ".join(names) if len(names) < 3 else ", ".join(names[:-1]) + " or " + names[-1]


def _require_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"unknown kind of quantity {kind!r}; known: {', '.join(KINDS)}")
    return kind


def _a(kind: str) -> str:
    return f"{KINDS[kind].article} {kind}"


def parse_quantity(text, kind: str | None = None, bare: str | None = None) -> Quantity:
    """Read ``text`` (``"14km/h"``, ``"30 deg"``, ``"0.1"`` or a number) as a ``kind`` of
    quantity (see ``KINDS``; None: whatever kind its unit names). A bare number is in
    ``bare``, a unit of ``kind`` (default: the SI unit). Raises InputError: not a number,
    an unknown unit, a unit of another kind."""
    if kind is not None:
        _require_kind(kind)
    hint = f"; expected {_a(kind)}, e.g. {KINDS[kind].example}" if kind else ""
    if isinstance(text, bool):
        raise InputError(f"{text!r} is not a number{hint}")
    if isinstance(text, (int, float)):
        number, unit = float(text), ""
    elif isinstance(text, str):
        match = _NUMBER.fullmatch(text)
        if match is None:
            what = f"{text!r} is not {_a(kind)}" if kind else f"{text!r} is not a number"
            raise InputError(f"{what}: expected a number with a unit, e.g. "
                             f"{KINDS[kind].example if kind else '30deg'}")
        number, unit = float(match["number"]), match["unit"]
    else:
        raise InputError(f"{text!r} is not a number{hint}")
    if not unit:
        if kind is None:
            return Quantity(number, None, "", number, True)
        unit = bare or KINDS[kind].si
        found = _LOOKUP.get(_key(unit))
        if found is None or found[0] != kind:
            raise ValueError(f"{bare!r} is not a unit of {kind}")
        _, shown, factor = found
        return Quantity(_to_si(number, factor), kind, shown, number, True)
    found = _LOOKUP.get(_key(unit))
    if found is None:
        takes = f": {_a(kind)} takes {unit_names(kind)}" if kind else (
            f"; known units: {', '.join(sorted({u for u, _, _ in _shown_units()}))}")
        raise InputError(f"unknown unit {unit!r} in {text!r}{takes}")
    found_kind, shown, factor = found
    if kind is not None and found_kind != kind:
        raise InputError(f"{text!r} is {_a(found_kind)}, not {_a(kind)} "
                         f"({unit_names(kind)})")
    return Quantity(_to_si(number, factor), found_kind, shown, number, False)


def _to_si(number: float, factor) -> float:
    """``number`` in SI: times ``factor``, or times and divided by a (factor, divisor) pair."""
    if isinstance(factor, tuple):
        return number * factor[0] / factor[1]
    return number * factor


def _shown_units():
    for name, kind in KINDS.items():
        for spellings, factor in kind.units:
            yield spellings[0], name, factor


def quantity(text, kind: str, bare: str | None = None) -> float:
    """``text`` as ``kind`` in SI (see ``parse_quantity``): ``quantity("14km/h", "speed")``
    is 3.888... m/s, ``quantity("30deg", "angle")`` 0.5236 rad, ``quantity(14, "speed",
    bare="km/h")`` 3.888... m/s."""
    return parse_quantity(text, kind, bare).value


def kind_of_unit(unit: str) -> str | None:
    """The kind whose SI unit is ``unit`` (a variable's unit: ``rad/s`` -> ``angular rate``);
    None for no unit or one not in ``KINDS``."""
    found = _LOOKUP.get(_key(unit)) if unit else None
    return found[0] if found is not None and found[2] == 1.0 else None


def kmh(value_kmh: float) -> float:
    """Speed in m/s from km/h."""
    return value_kmh / 3.6


def to_kmh(value_ms: float) -> float:
    """Speed in km/h from m/s."""
    return value_ms * 3.6


def deg(value_deg):
    """Angle in rad from degrees."""
    return np.deg2rad(value_deg)


def to_deg(value_rad):
    """Angle in degrees from rad."""
    return np.rad2deg(value_rad)

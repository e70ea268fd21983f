"""Case files: TOML with the tables [case], [particle], [wall], [gas], [state], [closures], [domain],
[time], [output] (and whatever a case kind or the DEM adds).

Every key is declared in a schema (:class:`Key`: default, type, allowed range, unit); a file or an
override with an unknown table or key, a missing required value or an out-of-range value raises
:class:`~tribopde.errors.InputError` naming the key, before anything is solved.  Overrides are
``"table.key=value"`` strings, the value read as a TOML value (``1e-4``, ``true``, ``"enskog"``).
"""
import copy
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..closures import ClosureChoice, State
from ..errors import InputError, check_range
from ..materials import Gas, Particle, Wall

REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One case-file key: default (REQUIRED if none), type (float, int, bool, str, or "number|str"),
    allowed interval, allowed string values, unit and a one-line description."""
    default: object = REQUIRED
    type: object = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    unit: str = ""
    doc: str = ""

    def check(self, name, value):
        if value is None:
            return None
        if self.type is bool:
            if not isinstance(value, bool):
                raise InputError(f"{name} = {value!r} must be true or false")
            return value
        if self.type is str or (self.type == "number|str" and isinstance(value, str)):
            if not isinstance(value, str):
                raise InputError(f"{name} = {value!r} must be a string")
            if self.choices and value not in self.choices:
                raise InputError(f"{name} = {value!r} is unknown: allowed are {', '.join(self.choices)}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{name} = {value!r} must be a number")
        if self.type is int:
            if value != int(value):
                raise InputError(f"{name} = {value!r} must be a whole number")
            value = int(value)
        x = check_range(name, value, self.lo, self.hi, self.lo_open, self.hi_open, self.unit)
        return value if self.type is int else x


POS = dict(lo=0, lo_open=True)

BASE_SCHEMA = {
    "case": {"kind": Key(type=str, doc="case kind: which model and geometry"),
             "title": Key("", str, doc="free text")},
    "particle": {"d": Key(250e-6, **POS, unit="m", doc="diameter"),
                 "rho": Key(1500.0, **POS, unit="kg/m3", doc="material density"),
                 "Y": Key(0.5e6, **POS, unit="Pa", doc="Young's modulus"),
                 "nu": Key(0.42, lo=-1, hi=0.5, lo_open=True, hi_open=True, doc="Poisson ratio"),
                 "e": Key(1.0, lo=0, hi=1, doc="particle-particle restitution coefficient")},
    "wall": {"Y": Key(0.5e6, **POS, unit="Pa"), "nu": Key(0.42, lo=-1, hi=0.5, lo_open=True, hi_open=True),
             "e": Key(1.0, lo=0, hi=1, doc="particle-wall restitution coefficient"),
             "q_eq": Key(None, unit="C", doc="equilibrium charge (or give dphi and delta_c)"),
             "dphi": Key(None, unit="V", doc="contact-potential difference (work-function difference / e)"),
             "delta_c": Key(None, **POS, unit="m", doc="cut-off distance of the charging model"),
             "specularity": Key(1e-3, lo=0, hi=1, doc="Johnson-Jackson specularity coefficient"),
             "potential": Key(0.0, unit="V", doc="wall potential")},
    "gas": {"rho": Key(1.2, lo=0, unit="kg/m3"), "mu": Key(1.8e-5, **POS, unit="Pa s")},
    "state": {"alpha": Key(0.35, lo=0, hi=1, hi_open=True, doc="solids volume fraction"),
              "theta": Key(0.01, **POS, unit="m2/s2", doc="granular temperature"),
              "g0": Key(None, lo=1, doc="overrides the g0 model (e.g. a DEM-measured value)")},
    "closures": {"g0": Key("carnahan-starling", "number|str", lo=1), "alpha_max": Key(0.64, **POS, hi=1, hi_open=True),
                 "conductivity": Key("collisional", str), "self_diffusion": Key("mean-free-path", str),
                 "wall_conductivity": Key("flux-weighted", str), "stresses": Key("collisional", str),
                 "drag": Key("wen-yu", str)},
    "domain": {"length": Key(None, **POS, unit="m", doc="periodic or wall-normal extent"),
               "cells": Key(None, int, lo=1, doc="cells along the length")},
    "time": {"t_end": Key(None, **POS, unit="s"), "dt": Key(None, **POS, unit="s")},
    "output": {"interval": Key(None, **POS, unit="s", doc="storage interval (default: t_end/50)"),
               "plots": Key(True, bool, doc="write PNG plots"),
               "progress": Key(True, bool, doc="show a progress bar")},
}


def merge_schemas(*schemas):
    """Union of schemas; a later schema may add tables and keys, or replace a key's spec."""
    out = {}
    for s in schemas:
        for table, keys in s.items():
            out.setdefault(table, {}).update(keys)
    return out


@dataclass
class Case:
    """A validated case: material objects, closure choice, state, and every table with defaults filled in.

    ``case["domain"]["length"]`` reads a table; :meth:`updated` returns a re-validated copy with overrides.
    """
    kind: str
    particle: Particle
    wall: Wall
    gas: Gas
    state: State
    closures: ClosureChoice
    tables: dict
    source: str | None = None

    def __getitem__(self, table):
        return self.tables[table]

    @property
    def q_eq(self):
        """Equilibrium charge of the wall for this particle [C]."""
        return self.wall.equilibrium_charge(self.particle)

    @property
    def g0(self):
        """g0 of the uniform state: [state] g0 if given, else the closure's model at [state] alpha."""
        return self.state.g0 if self.state.g0 is not None else self.closures.g0_of(self.state.alpha)

    def to_dict(self):
        """The inputs as plain nested dicts (what summary.json records)."""
        return copy.deepcopy({t: {k: v for k, v in keys.items() if v is not None} for t, keys in self.tables.items()})

    def updated(self, overrides=(), **tables):
        """A new validated case with ``"table.key=value"`` overrides and/or ``table={key: value}`` updates."""
        raw = self.to_dict()
        for t, kv in tables.items():
            raw.setdefault(t, {}).update(kv)
        return case_from_dict(raw, overrides, source=self.source)


def _kind_schema(kind):
    from . import kind_schema
    return kind_schema(kind)


def parse_override(text):
    """``"table.key=value"`` -> (table, key, value), the value parsed as TOML (a bare word is a string)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise InputError(f"--set {text!r}: expected table.key=value, e.g. particle.d=1e-4")
    name, value = text.split("=", 1)
    table, key = name.strip().split(".", 1)
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return table, key, parsed


def case_from_dict(raw, overrides=(), source=None):
    """Validate a nested dict (as read from TOML) plus overrides and build a :class:`Case`."""
    raw = copy.deepcopy(raw)
    for text in overrides:
        table, key, value = parse_override(text)
        raw.setdefault(table, {})[key] = value
    kind = raw.get("case", {}).get("kind")
    if kind is None:
        raise InputError("case.kind is missing: the case file needs [case] kind = \"...\" "
                         f"(one of {', '.join(_known_kinds())})")
    schema = merge_schemas(BASE_SCHEMA, _kind_schema(kind))
    tables = {}
    for table, keys in raw.items():
        if table not in schema:
            raise InputError(f"[{table}] is not a table of a {kind} case: allowed are {', '.join(schema)}")
        if not isinstance(keys, dict):
            raise InputError(f"{table} must be a table, got {keys!r}")
        for key in keys:
            if key not in schema[table]:
                raise InputError(f"{table}.{key} is not a key of a {kind} case: allowed in [{table}] are "
                                 f"{', '.join(schema[table])}")
    for table, keys in schema.items():
        tables[table] = {}
        for key, spec in keys.items():
            value = raw.get(table, {}).get(key, spec.default)
            if value is REQUIRED:
                raise InputError(f"{table}.{key} is missing: a {kind} case needs it"
                                 + (f" ({spec.doc}, {spec.unit})" if spec.doc else ""))
            tables[table][key] = spec.check(f"{table}.{key}", value)
    choice = ClosureChoice(**tables["closures"])
    state = State(**tables["state"]).validated(choice)
    return Case(kind=kind, particle=Particle(**tables["particle"]), wall=Wall(**tables["wall"]),
                gas=Gas(**tables["gas"]), state=state, closures=choice, tables=tables,
                source=None if source is None else str(source))


def load_case(path, overrides=()):
    """Read and validate a case file; ``overrides`` are ``"table.key=value"`` strings (``--set``)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"case file {str(path)!r} does not exist")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"case file {str(path)!r} is not valid TOML: {exc}") from None
    return case_from_dict(raw, overrides, source=path)


def as_case(case, overrides=()):
    """A validated :class:`Case` from a case-file path, a nested dict of tables or a :class:`Case`,
    with ``"table.key=value"`` overrides applied."""
    if isinstance(case, Case):
        return case.updated(overrides) if overrides else case
    if isinstance(case, dict):
        return case_from_dict(case, overrides)
    return load_case(case, overrides)


def _known_kinds():
    from . import KINDS
    return list(KINDS)

"""Case files and the kind registry: TOML with the tables [case], [particle], [wall], [gas], [state], [closures], [domain],
[time], [output] (and whatever a case kind or the DEM adds).

Every key is declared in a schema (:class:`Key`: default, type, allowed range, unit); a file or an
override with an unknown table or key, a missing required value or an out-of-range value raises
:class:`~tribopde.errors.InputError` naming the key, before anything is solved.  Overrides are
``"table.key=value"`` strings, the value read as a TOML value (``1e-4``, ``true``, ``"enskog"``).
"""
import copy
import difflib
import importlib
import math
import os
import tomllib
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..closures import ClosureChoice, State
from ..errors import InputError, check_range, describe_range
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
    range_note: str = ""

    def describe(self):
        """The allowed values in words: ``> 0``, ``in (-1, 0.5)``, ``one of a, b``, ``true or false``."""
        if self.range_note:
            return self.range_note
        if self.type is bool:
            return "true or false"
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.type is str:
            return "a name"
        text = describe_range(self.lo, self.hi, self.lo_open, self.hi_open)
        text = "any finite number" if text == "any number" else text
        return ("a whole number " + text) if self.type is int else text + (" or a name" if self.type == "number|str"
                                                                              else "")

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
                raise InputError(f"{name} = {value!r} is unknown: {did_you_mean(value, self.choices)}allowed are "
                                 f"{', '.join(self.choices)}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{name} = {value!r} must be a number")
        if not math.isfinite(value):
            check_range(name, value, self.lo, self.hi, self.lo_open, self.hi_open, self.unit)  # refuses it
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
    "state": {"alpha": Key(0.35, doc="solids volume fraction", range_note="in (0, closures.alpha_max)"),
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


KINDS = {
    # kind name -> module (imported only when a case of that kind is loaded or run)
    "uniform": "tribopde.cases.uniform",
    "periodic_box": "tribopde.cases.charge",
    "channel": "tribopde.cases.charge",
    "homogeneous_cooling": "tribopde.cases.cooling",
    "riser": "tribopde.cases.riser",
    "column": "tribopde.cases.column",
    "bubbling_bed": "tribopde.cases.bubbling_bed",
    "riser_transient": "tribopde.cases.riser_transient",
}
DEM_KINDS = {
    # kind name -> module with the DEM version of that case (it runs tribopde.dem)
    "periodic_box": "tribopde.cases.dem",
    "channel": "tribopde.cases.dem",
}


def kind_module(kind, registry=None):
    """The module that solves ``kind`` (from :data:`KINDS`, or ``registry``)."""
    registry = KINDS if registry is None else registry
    if kind not in registry:
        raise InputError(f"case.kind = {kind!r} is unknown: {did_you_mean(kind, registry)}allowed are "
                         f"{', '.join(registry) or '(none yet)'}")
    return importlib.import_module(registry[kind])


def kind_schema(kind):
    """Schema additions of a kind: its Eulerian module's SCHEMA, plus the DEM's where the DEM runs it."""
    module = kind_module(kind)
    schemas = [getattr(module, "SCHEMAS", {}).get(kind, getattr(module, "SCHEMA", {}))]
    if kind in DEM_KINDS:
        schemas.append(importlib.import_module(DEM_KINDS[kind]).SCHEMA)
    return merge_schemas(*schemas)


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
    warnings: list = field(default_factory=list)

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
                         f"(one of {', '.join(KINDS)})")
    schema = merge_schemas(BASE_SCHEMA, kind_schema(kind))
    tables = {}
    for table, keys in raw.items():
        if table not in schema:
            raise InputError(f"[{table}] is not a table of a {kind} case: {did_you_mean(table, schema)}allowed are "
                             f"{', '.join(schema)}")
        if not isinstance(keys, dict):
            raise InputError(f"{table} must be a table, got {keys!r}")
        for key in keys:
            if key not in schema[table]:
                raise InputError(f"{table}.{key} is not a key of a {kind} case: {did_you_mean(key, schema[table])}"
                                 f"allowed in [{table}] are {', '.join(schema[table])}")
    for table, keys in schema.items():
        tables[table] = {}
        for key, spec in keys.items():
            value = raw.get(table, {}).get(key, spec.default)
            if value is REQUIRED:
                raise InputError(f"{table}.{key} is missing: a {kind} case needs it"
                                 + (f" ({spec.doc}, {spec.unit})" if spec.doc else ""))
            tables[table][key] = spec.check(f"{table}.{key}", value)
    choice = ClosureChoice(**tables["closures"])
    check_range("state.alpha", tables["state"]["alpha"], 0, choice.alpha_max, True, True)
    state = State(**tables["state"])
    particle, wall = Particle(**tables["particle"]), Wall(**own_fields(Wall, tables["wall"]))
    gas = Gas(**tables["gas"])
    notes = check_rules(kind, tables, particle, wall, state, choice, gas)
    for note in notes:
        warnings.warn(note, InputWarning, stacklevel=2)
    return Case(kind=kind, particle=particle, wall=wall, gas=gas, state=state, closures=choice,
                tables=tables, source=None if source is None else str(source), warnings=notes)


def own_fields(cls, table):
    """The keys of ``table`` that are fields of the dataclass ``cls`` (a kind may add keys to a shared table that
    it reads itself, e.g. the 2-D model's ``[wall] solids``)."""
    names = {f.name for f in fields(cls)}
    return {k: v for k, v in table.items() if k in names}


class InputWarning(UserWarning):
    """A valid input that is likely to give an inaccurate result (e.g. an unresolved screening length)."""


def did_you_mean(word, allowed):
    """``"did you mean t_end? "`` for the allowed name nearest to ``word`` (difflib), or ``""``."""
    close = difflib.get_close_matches(str(word), [str(a) for a in allowed], n=1, cutoff=0.6)
    return f"did you mean {close[0]}? " if close else ""


# Peak memory of a 1-D run per cell [bytes]: the growth of the peak resident size between runs at 5e4 and 2e5
# cells (riser: 1e3 cells, its largest grid is small), solver fill included.  A 2-D grid needs more per cell.
BYTES_PER_CELL = {"periodic_box": 35e3, "channel": 3.5e3, "homogeneous_cooling": 1.5e3, "column": 5.2e3,
                  "riser": 368e3, "bubbling_bed": 22e3}
RESOLVED_SCREENING = 1.0
"""Cells per screening length below which a channel warns: the steady wall charge is off by 8 % at 0.36,
1.2 % at 0.71, 0.1 % at 1.43 cells per screening length (models/channel.toml, alpha = 0.35)."""


def time_span(time, tau):
    """(t_end, dt) [s] of a ``[time]`` table with ``t_end``/``dt`` in seconds or, where not given,
    ``t_end_tau`` tau and tau/``steps_per_tau`` (tau: the case's own time scale [s]); dt > t_end is refused."""
    t_end = time["t_end"] if time["t_end"] is not None else time["t_end_tau"] * tau
    dt = time["dt"] if time["dt"] is not None else tau / time["steps_per_tau"]
    if dt > t_end:
        raise InputError(f"time.dt = {dt:g} is out of range: must be <= time.t_end = {t_end:g} [s]")
    return t_end, dt


SINKING_BED_KINDS = ("column", "bubbling_bed")
"""Kinds with a bed resting on a distributor under gravity: their particles must be denser than the gas."""


def check_rules(kind, tables, particle, wall, state, choice, gas=None):
    """The cross-field rules of a case (after every key passed its own range): time.dt <= time.t_end,
    particle.d below the domain's extents, dem.dt <= dem.run, gas lighter than the particles in the kinds whose
    bed must sink (:data:`SINKING_BED_KINDS`), a run that fits in the available memory.
    Raises InputError; returns the warnings (a channel grid coarser than the screening length)."""
    if kind in SINKING_BED_KINDS and gas is not None and gas.rho >= particle.rho:
        raise InputError(f"gas.rho = {gas.rho:g} is out of range: must be < particle.rho = {particle.rho:g} "
                         "[kg/m3] (the solids must sink)")
    t = tables.get("time", {})
    if _number(t.get("dt")) and _number(t.get("t_end")) and t["dt"] > t["t_end"]:
        raise InputError(f"time.dt = {t['dt']:g} is out of range: must be <= time.t_end = {t['t_end']:g} [s]")
    dom = tables.get("domain", {})
    for extent in ("length", "width"):
        if _number(dom.get(extent)) and particle.d >= dom[extent]:
            raise InputError(f"particle.d = {particle.d:g} is out of range: must be < domain.{extent} = "
                             f"{dom[extent]:g} [m] (the particles must fit in the domain)")
    dem = tables.get("dem", {})
    if _number(dem.get("dt")) and _number(dem.get("run")) and dem["dt"] > dem["run"]:
        raise InputError(f"dem.dt = {dem['dt']:g} is out of range: must be <= dem.run = {dem['run']:g} [t*]")
    cells = cell_count(kind, tables)
    if cells and kind in BYTES_PER_CELL:
        name = "domain.nx x domain.ny" if "nx" in tables.get("domain", {}) else "domain.cells"
        check_memory(name, cells, cells * BYTES_PER_CELL[kind],
                     f"{BYTES_PER_CELL[kind] / 1e3:.3g} kB per cell of a {kind} run")
    notes = []
    if kind == "channel" and cells:
        from ..closures import evaluate
        screening = evaluate(particle, wall, state, choice)["screening_length"][0]
        per = screening / (dom["length"] / dom["cells"])
        if per < RESOLVED_SCREENING:
            notes.append(f"domain.cells = {dom['cells']} resolves the screening length ({screening:.3g} m) with "
                         f"{per:.2g} cells: below {RESOLVED_SCREENING:g} cell per screening length the wall charge "
                         f"is off by 1 % or more; use domain.cells >= {math.ceil(dom['length'] / screening)}")
    return notes


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def cell_count(kind, tables):
    """Cells of the kind's grid: domain.nx x domain.ny (the bed), or domain.cells (times domain.cells_y on a 2-D
    grid, twice on the riser's full width), 0 without a grid."""
    dom = tables.get("domain", {})
    if _number(dom.get("nx")) and _number(dom.get("ny")):
        return dom["nx"] * dom["ny"]
    if not _number(dom.get("cells")):
        return 0
    n = dom["cells"] * (dom.get("cells_y") or 1)
    return 2 * n if kind == "riser" and dom.get("symmetric") is False else n


def available_memory():
    """Memory available to a new run [bytes] (Linux MemAvailable; else free physical pages; None if unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(name, value, need, basis, remedy="use a smaller grid"):
    """Refuse ``name = value`` if the run needs more than the available memory (``need`` bytes, from ``basis``)."""
    have = available_memory()
    if have is not None and need > have:
        raise InputError(f"{name} = {value:.3g} needs about {_bytes(need)} of memory ({basis}); this machine has "
                         f"{_bytes(have)} available: {remedy}")


def _bytes(n):
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000


def load_case(path, overrides=()):
    """Read and validate a case file; ``overrides`` are ``"table.key=value"`` strings (``--set``)."""
    if str(path) in ("-", "/dev/stdin"):
        raise InputError("case file: standard input is not read; give the path of a .toml case file")
    path = Path(path)
    if not path.exists():
        raise InputError(f"case file {str(path)!r} does not exist")
    if path.is_dir():
        raise InputError(f"case file {str(path)!r} is a directory: give the path of a .toml case file")
    if not path.is_file():
        raise InputError(f"case file {str(path)!r} is not a regular file (a pipe or a device?): give the path of a "
                         ".toml case file")
    try:
        raw = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"case file {str(path)!r} is not a text file (not UTF-8): give a TOML case file") from None
    except OSError as exc:
        raise InputError(f"case file {str(path)!r} cannot be read: {exc.strerror}") from None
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

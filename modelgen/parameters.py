"""Named model parameters with values, units and validation rules (Appendix A by default)."""

from __future__ import annotations

import difflib
import json
import math
import numbers
import os
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ParameterError

__all__ = [
    "SPEED",
    "ParameterSpec",
    "Catalogue",
    "ParameterSet",
    "APPENDIX_A",
    "RULES",
    "MAX_MAGNITUDE",
    "MIN_POSITIVE",
    "MAX_FILE_BYTES",
    "accepted", "accepted_rows", "RULE_INTERVALS",
    "catalogue_from_names",
    "values_key",
    "C_LOW",
    "AD_PARALLEL",
    "AD_PASSIVE_TARGET",
    "HYDRAULIC_SPECS",
]

#: The validation rules a parameter can carry, with the sentence used when it is broken.
RULES = {
    "positive": ("must be positive", lambda v: v > 0),
    "nonnegative": ("must be non-negative", lambda v: v >= 0),
    "finite": ("must be finite", lambda v: True),
}

#: The plausibility bounds every value must meet besides its rule: ``|value| <= MAX_MAGNITUDE``, and a
#: ``"positive"`` value (a mass, inertia, length, stiffness, weight) at least ``MIN_POSITIVE``. Every
#: parameter of the thesis's models lies between 1e-10 and 1.5e9 in SI units; outside these bounds the
#: linearised matrices (``k a^2 / I_x`` and the like) and the Riccati solutions overflow or lose all
#: precision, so such a value is refused here, naming it, instead of giving NaN or Infinity later.
MAX_MAGNITUDE = 1e12
MIN_POSITIVE = 1e-12
#: The largest parameter file read, bytes (1 MiB); a file is refused unless it is a regular file.
MAX_FILE_BYTES = 1024 ** 2


@dataclass(frozen=True)
class ParameterSpec:
    """One named parameter: its symbol, default value, unit and rule.

    Parameters
    ----------
    name : str
        The name used in files and on the command line (``k_f``, ``M_s``, ``w2``).
    value : float
        The default value.
    unit : str
        SI unit, for display.
    rule : {'positive', 'nonnegative', 'finite'}
        What a valid value must satisfy (every value must also be finite).
    description : str
        One line saying what the parameter is.
    """

    name: str
    value: float
    unit: str
    rule: str
    description: str

    def __post_init__(self):
        if self.rule not in RULES:
            raise ParameterError(f"unknown rule {self.rule!r} for parameter {self.name!r} (known: {', '.join(RULES)})")
        _checked_value(self, self.value, "default of ")

    @property
    def symbol(self):
        """The sympy symbol of this parameter (real; positive where the rule says so)."""
        return _symbol(self.name, self.rule)


def _symbol(name: str, rule: str):
    import sympy as sp          # not at import: a backend that only validates values needs no sympy

    if rule == "positive":
        return sp.Symbol(name, positive=True)
    if rule == "nonnegative":
        return sp.Symbol(name, nonnegative=True)
    return sp.Symbol(name, real=True)


class Catalogue(Mapping):
    """An ordered, read-only collection of :class:`ParameterSpec`, keyed by name.

    A model owns one catalogue; a :class:`ParameterSet` holds values for it.
    """

    def __init__(self, title: str, specs):
        self.title = title
        self._specs = {}
        for spec in specs:
            if spec.name in self._specs:
                raise ParameterError(f"parameter {spec.name!r} is listed twice in {title}")
            self._specs[spec.name] = spec

    def __getitem__(self, name):
        return self._specs[name]

    def __iter__(self):
        return iter(self._specs)

    def __len__(self):
        return len(self._specs)

    def symbol(self, name: str):
        """The sympy symbol of parameter ``name``."""
        return self[name].symbol

    @property
    def symbols(self) -> tuple:
        """All symbols, in catalogue order."""
        return tuple(spec.symbol for spec in self._specs.values())

    def defaults(self) -> "ParameterSet":
        """The parameter set holding every default value."""
        return ParameterSet(self)

    def parameter_set(self, params=None) -> "ParameterSet":
        """``params`` (None, a ParameterSet, a dict of changes or a vector in catalogue order) as a set of this
        catalogue's parameters, checked against its rules.

        Raises
        ------
        ParameterError
            For an unknown name, a value its rule refuses, or a vector of the wrong length.
        """
        if params is None:
            return self.defaults()
        if isinstance(params, ParameterSet):
            return ParameterSet(self, dict(params))
        if isinstance(params, Mapping):
            return self.defaults().replace(**params)
        arr = np.asarray(params)
        if arr.dtype.kind not in "fiu":
            raise ParameterError(f"`params` must be a ParameterSet, a dict or a vector of numbers "
                                 f"(got {type(params).__name__} of {arr.dtype})")
        vec = arr.astype(float).reshape(-1)
        if vec.size != len(self):
            raise ParameterError(f"`params` has {vec.size} values for the {len(self)} parameters of {self.title!r}")
        if not np.all(np.isfinite(vec)):
            bad = [name for name, v in zip(self, vec) if not np.isfinite(v)]
            raise ParameterError(f"`params` must be finite (not at {', '.join(bad)})")
        return ParameterSet(self, dict(zip(self, map(float, vec))))

    def __repr__(self):
        return f"Catalogue({self.title!r}, {len(self)} parameters)"


class ParameterSet(Mapping):
    """Validated numeric values for every parameter of a :class:`Catalogue`.

    Values not given take the catalogue's defaults. The set is immutable:
    :meth:`replace` returns a new, validated set. Every value is checked
    before the set exists, so a half-valid set is never seen.

    Parameters
    ----------
    catalogue : Catalogue
        The parameters this set gives values for.
    values : mapping of str to float, optional
        Values that differ from the defaults.
    source : str, optional
        Where the values came from (a file name), used in error messages.

    Raises
    ------
    ParameterError
        If a name is unknown, a value is not a finite real number, or a value
        breaks the parameter's rule. The message names the parameter and the rule.
    """

    def __init__(self, catalogue: Catalogue, values: Mapping | None = None, *, source: str | None = None):
        self.catalogue = catalogue
        self.source = source
        merged = {name: float(spec.value) for name, spec in catalogue.items()}
        prefix = f"{source}: " if source else ""
        if values is not None and not isinstance(values, Mapping):
            raise ParameterError(f"{prefix}parameter values must be a mapping of name to value "
                                 f"(got {type(values).__name__})")
        for name, raw in (values or {}).items():
            if name not in catalogue:
                raise ParameterError(prefix + _unknown_message(name, catalogue))
            merged[name] = _checked_value(catalogue[name], raw, prefix)
        self._values = merged

    # Mapping interface -------------------------------------------------
    def __getitem__(self, name):
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

    def __repr__(self):
        changed = {k: v for k, v in self._values.items() if v != self.catalogue[k].value}
        return f"ParameterSet({self.catalogue.title!r}, changed={changed})"

    def __eq__(self, other):
        return (
            isinstance(other, ParameterSet)
            and other.catalogue is self.catalogue
            and other._values == self._values
        )

    def __hash__(self):
        return hash(tuple(self._values.items()))

    # Construction -----------------------------------------------------
    def replace(self, **changes) -> "ParameterSet":
        """A new set with ``changes`` applied on top of this one's values."""
        values = dict(self._values)
        values.update(changes)
        return ParameterSet(self.catalogue, values, source=self.source)

    @classmethod
    def from_file(cls, path, catalogue: Catalogue) -> "ParameterSet":
        """Load a TOML (``.toml``) or JSON (``.json``) file listing the values that change.

        The file is one flat table of ``name = value``. Nothing is used unless
        the whole file is valid.

        Notes
        -----
        Only a regular file (or a link to one) is read, never a FIFO or a
        device, and at most :data:`MAX_FILE_BYTES`; its text must be UTF-8.
        A parameter file has no nesting: a table or list anywhere is refused,
        also one nested too deeply for the parser to follow. Every value must
        be a real number meeting its rule and the bounds :data:`MAX_MAGNITUDE`
        and :data:`MIN_POSITIVE` (so an integer of more than 13 digits is out).

        Raises
        ------
        ParameterError
            If the file cannot be read or parsed, is not a flat table, or any
            entry is invalid; the one-line message names the file and the
            parameter.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise ParameterError(
                f"{path}: parameter files must end in .toml or .json (got {suffix or 'no suffix'!r})"
            )
        text = _read_regular_file(path)
        kind = suffix[1:].upper()
        try:
            if suffix == ".toml":
                data = tomllib.loads(text.decode("utf-8"))
            else:
                data = json.loads(text.decode("utf-8"), object_pairs_hook=_no_duplicates)
        except UnicodeDecodeError as exc:
            raise ParameterError(f"{path}: parameter file is not UTF-8 text (byte {exc.start})") from None
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise ParameterError(f"{path}: not valid {kind}: {_one_line(exc)}") from None
        except _DuplicateKey as exc:
            raise ParameterError(f"{path}: parameter {_short(exc.args[0])} is given twice") from None
        except RecursionError:
            raise ParameterError(f"{path}: nested too deeply to read; a parameter file is one flat table "
                                 "of name = value") from None
        except ValueError as exc:
            if "integer string conversion" in str(exc):
                # Python refuses an integer literal of more than sys.get_int_max_str_digits() digits
                raise ParameterError(f"{path}: not valid {kind}: an integer is too long to read (values must be "
                                     f"at most {MAX_MAGNITUDE:g} in magnitude)") from None
            raise ParameterError(f"{path}: not valid {kind}: {_one_line(exc)}") from None
        if not isinstance(data, dict):
            raise ParameterError(f"{path}: expected a table of name = value, got {type(data).__name__}")
        for key, value in data.items():
            if isinstance(value, (dict, list)):
                raise ParameterError(f"{path}: {_short(key)} is a {'table' if isinstance(value, dict) else 'list'}; "
                                     "a parameter file is one flat table of name = value")
        return cls(catalogue, data, source=str(path))

    # Use ---------------------------------------------------------------
    def symbol_values(self) -> dict:
        """``{symbol: value}`` for substitution into sympy expressions."""
        return {self.catalogue.symbol(name): value for name, value in self._values.items()}

    def vector(self, symbols) -> np.ndarray:
        """The values of ``symbols`` (sympy symbols of this catalogue), as a float array."""
        by_name = self._values
        return np.array([by_name[s.name] for s in symbols], dtype=float)

    def changed(self) -> dict:
        """The entries that differ from the catalogue defaults."""
        return {k: v for k, v in self._values.items() if v != self.catalogue[k].value}


class _DuplicateKey(Exception):
    pass


def _no_duplicates(pairs):
    seen = {}
    for key, value in pairs:
        if key in seen:
            raise _DuplicateKey(key)
        seen[key] = value
    return seen


def _read_regular_file(path: Path) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most :data:`MAX_FILE_BYTES`, else a ParameterError.

    The type is checked before opening (a FIFO would block ``open``, a device
    would never end) and again on the open descriptor, which is opened
    non-blocking, so that a file swapped in between cannot hang or flood the read.
    """
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise ParameterError(f"{path}: not a regular file ({_file_kind(info.st_mode)}); "
                                 "a parameter file must be a regular file")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                raise ParameterError(f"{path}: not a regular file ({_file_kind(info.st_mode)}); "
                                     "a parameter file must be a regular file")
            if info.st_size > MAX_FILE_BYTES:
                raise ParameterError(f"{path}: parameter file is {info.st_size} bytes, more than the limit of "
                                     f"{MAX_FILE_BYTES} bytes (1 MiB)")
            chunks, size = [], 0
            while size <= MAX_FILE_BYTES:
                chunk = os.read(fd, MAX_FILE_BYTES + 1 - size)
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
        finally:
            os.close(fd)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read parameter file ({exc.strerror or exc})") from None
    if size > MAX_FILE_BYTES:
        raise ParameterError(f"{path}: parameter file is more than the limit of {MAX_FILE_BYTES} bytes (1 MiB)")
    return b"".join(chunks)


def _file_kind(mode) -> str:
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def _short(value, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters: a message stays one readable line."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 5] + "...'" if text[:1] in "'\"" else text[:limit - 3] + "..."


def _one_line(exc) -> str:
    return " ".join(str(exc).split())[:200]


def _unknown_message(name, catalogue) -> str:
    close = difflib.get_close_matches(str(name), list(catalogue), n=1) if isinstance(name, str) and len(name) < 100 else []
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"unknown parameter {_short(name)}{hint} (known: {', '.join(catalogue)})"


def _checked_value(spec: ParameterSpec, raw, prefix: str) -> float:
    """``raw`` as a float meeting ``spec``'s rule and the bounds, or a ParameterError naming the parameter."""
    name = f"{prefix}parameter {spec.name!r}"
    if isinstance(raw, bool) or not isinstance(raw, numbers.Real):
        raise ParameterError(f"{name} must be a number (got {type(raw).__name__} {_short(raw)})")
    if isinstance(raw, numbers.Integral) and abs(int(raw)) > MAX_MAGNITUDE:
        # compared as an integer: float() of a 400-digit integer would overflow
        n = abs(int(raw))
        digits = len(str(n)) if n.bit_length() < 13000 else f"about {int(n.bit_length() * math.log10(2)) + 1}"
        raise ParameterError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude "
                             f"(got an integer of {digits} digits)")
    try:
        value = float(raw)
    except (OverflowError, ValueError, TypeError):
        raise ParameterError(f"{name} must be a finite number (got {type(raw).__name__} {_short(raw)})") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite (got {value!r})")
    sentence, ok = RULES[spec.rule]
    if not ok(value):
        raise ParameterError(f"{name} {sentence} (got {value!r})")
    if abs(value) > MAX_MAGNITUDE:
        raise ParameterError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (got {value!r}): "
                             "outside the bounds modelgen accepts for any parameter")
    if spec.rule == "positive" and value < MIN_POSITIVE:
        raise ParameterError(f"{name} must be at least {MIN_POSITIVE:g} (got {value!r}): smaller positive values "
                             "make the model's matrices overflow")
    return value


def accepted(spec, values) -> np.ndarray:
    """Where :func:`_checked_value` accepts each of the float ``values`` of ``spec``, all at once (a sweep's table):
    finite, its rule, at most ``MAX_MAGNITUDE`` in magnitude, and a positive one at least ``MIN_POSITIVE``."""
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(v) & np.asarray(RULES[spec.rule][1](v), dtype=bool) & (np.abs(v) <= MAX_MAGNITUDE)
        if spec.rule == "positive":
            ok &= v >= MIN_POSITIVE
    return ok


def accepted_rows(catalogue, names, table) -> np.ndarray:
    """Where every value of a row of ``table`` (float, ``(n, len(names))``, column ``j`` the parameter ``names[j]``
    of ``catalogue``) meets its parameter's rule and the bounds (a sweep's table, a batch's vectors): each column's
    interval of :data:`RULE_INTERVALS` (what :func:`accepted` accepts), compared with the whole table at once."""
    table = np.asarray(table, dtype=float)
    bounds = _column_bounds(catalogue, tuple(names))
    if bounds is None:                                   # a rule without an interval: each rule's columns apart
        specs = [catalogue[name] for name in names]
        by_rule = {}
        for j, spec in enumerate(specs):
            by_rule.setdefault(spec.rule, (spec, []))[1].append(j)
        ok = np.ones(table.shape[0], dtype=bool)
        for spec, columns in by_rule.values():
            ok &= accepted(spec, table[:, columns]).all(axis=1)
        return ok
    lo, hi = bounds
    return ((table >= lo) & (table <= hi)).all(axis=1)   # NaN and the infinities fail one of the two


#: Each rule's values with the bounds, as ``lo <= value <= hi`` (NaN fails both): what :func:`_checked_value`
#: accepts of a float (:func:`accepted`).
RULE_INTERVALS = {"positive": (MIN_POSITIVE, MAX_MAGNITUDE), "nonnegative": (0.0, MAX_MAGNITUDE),
              "finite": (-MAX_MAGNITUDE, MAX_MAGNITUDE)}


def _column_bounds(catalogue, names: tuple):
    """``(lo, hi)``, float arrays (len(names),) of the names' intervals (:data:`RULE_INTERVALS`), kept on the catalogue
    (read-only once made) by the names; ``None`` where a name's rule has none."""
    own = getattr(catalogue, "__dict__", None)          # (a plain mapping of specs: nowhere to keep them)
    kept = own.setdefault("_column_bounds", {}) if own is not None else {}
    bounds = kept.get(names)
    if bounds is None:
        rules = [catalogue[name].rule for name in names]
        if not all(rule in RULE_INTERVALS for rule in rules):
            return None
        lo, hi = (np.array([RULE_INTERVALS[rule][i] for rule in rules], dtype=float) for i in (0, 1))
        lo.setflags(write=False)
        hi.setflags(write=False)
        bounds = (lo, hi)
        if len(kept) >= 64:                              # a study of many subsets of names: the recent ones
            kept.clear()
        kept[names] = bounds
    return bounds


def catalogue_from_names(title: str, names, defaults, specs=(), rules=None, units=None) -> Catalogue:
    """A catalogue for parameters known by name and default only (a compiled model's metadata).

    Parameters
    ----------
    title : str
    names, defaults : sequences of equal length
        The parameters in the model's order and their default values.
    specs : iterable of ParameterSpec
        Where each name's unit, rule and description are taken from (the
        first spec of that name); a name none of them has gets the rule
        ``"finite"`` (and the bounds every value meets).
    rules : sequence of str, optional
        One rule per name; where given, it overrides the spec's.
    units : sequence of str, optional
        One unit per name; where given, it overrides the spec's.

    Raises
    ------
    ParameterError
        If the lengths differ, or a default breaks its rule.
    """
    names, defaults = list(names), list(defaults)
    if (len(names) != len(defaults) or (rules is not None and len(rules) != len(names))
            or (units is not None and len(units) != len(names))):
        raise ParameterError(f"{title}: {len(names)} parameter names, {len(defaults)} defaults"
                             + ("" if rules is None else f", {len(rules)} rules")
                             + ("" if units is None else f", {len(units)} units"))
    known = {}
    for spec in specs:
        known.setdefault(spec.name, spec)
    out = []
    for i, (name, value) in enumerate(zip(names, defaults)):
        spec = known.get(name)
        rule = rules[i] if rules is not None else (spec.rule if spec else "finite")
        if not isinstance(rule, str) or rule not in RULES:
            raise ParameterError(f"{title}: unknown rule {rule!r} for parameter {name!r} (known: {', '.join(RULES)})")
        unit = units[i] if units is not None else spec.unit if spec else ""
        if not isinstance(unit, str):
            raise ParameterError(f"{title}: the unit of parameter {name!r} must be text (got {unit!r})")
        out.append(ParameterSpec(name, float(value), unit, rule, spec.description if spec else ""))
    return Catalogue(title, out)


def values_key(params):
    """A hashable key of parameter values as given (an array, a set, a dict of numbers; ``1`` and ``1.0``
    differ), or ``None`` for anything else: what a backend keys its validated vectors by."""
    if isinstance(params, np.ndarray) and params.dtype.kind == "f":
        return ("array", params.dtype.str, params.shape, params.tobytes())
    if isinstance(params, ParameterSet):         # the vector depends on the values alone (checked by this model)
        return ("set", tuple(params.items()))
    if isinstance(params, dict) and all(isinstance(k, str) and type(v) in (float, int) for k, v in params.items()):
        return ("dict", tuple((k, type(v).__name__, v) for k, v in params.items()))


def _spec(name, value, unit, rule, description):
    return ParameterSpec(name, float(value), unit, rule, description)


#: Appendix A of the thesis: the vehicle, the LQR weights and the observer noise.
#: The forward speed of every simulation of the thesis, 24.59 m/s (55 mph), section 3.4.
SPEED = 24.59

APPENDIX_A = Catalogue(
    "Appendix A",
    [
        _spec("a", 0.945, "m", "positive", "CG to front axle"),
        _spec("b", 1.718, "m", "positive", "CG to rear axle"),
        _spec("c_f", 348, "N s/m", "nonnegative", "front damping coefficient"),
        _spec("c_r", 782, "N s/m", "nonnegative", "rear damping coefficient"),
        _spec("I_x", 438, "kg m^2", "positive", "sprung-mass roll inertia"),
        _spec("I_y", 2337, "kg m^2", "positive", "sprung-mass pitch inertia"),
        _spec("k_f", 12480, "N/m", "positive", "front spring stiffness"),
        _spec("k_r", 15730, "N/m", "positive", "rear spring stiffness"),
        _spec("k_t", 240000, "N/m", "positive", "tyre stiffness"),
        _spec("M_s", 876, "kg", "positive", "sprung mass"),
        _spec("M_1", 153, "kg", "positive", "left front unsprung mass"),
        _spec("M_2", 85, "kg", "positive", "left rear unsprung mass"),
        _spec("M_3", 153, "kg", "positive", "right front unsprung mass"),
        _spec("M_4", 85, "kg", "positive", "right rear unsprung mass"),
        _spec("t_f", 1.512, "m", "positive", "front track"),
        _spec("t_r", 1.470, "m", "positive", "rear track"),
        _spec("q_1", 10, "1/(m^2 s), 1/(rad^2 s)", "nonnegative", "weight on relative chassis motion"),
        _spec("q_2", 7.5, "s/m^2, s/rad^2", "nonnegative", "weight on chassis velocity"),
        _spec("q_3", 50, "1/(m^2 s)", "nonnegative", "weight on tyre compression"),
        _spec("q_4", 5e-7, "1/(N^2 s)", "nonnegative", "weight on spring force"),
        _spec("q_5", 5e-7, "1/(N^2 s)", "nonnegative", "weight on damping force"),
        _spec("q_6", 5e-7, "1/(N^2 s)", "positive", "weight on control force (R = q_6 I)"),
        _spec("q_7", 1e-10, "-", "nonnegative", "unexplained in the thesis; most likely a shift that makes the road integrators stable for a general Riccati solver (see modelgen.linear.control); not used"),
        _spec("w2", 1e-6, "m^2", "positive", "mean square measurement noise (w-bar squared)"),
        _spec("zr2", 6.375e-7, "m^2", "nonnegative", "mean square road height (z-bar_r squared)"),
    ],
)

# The extra parameters of the thesis's model variants (modelgen.symbolic.semiactive, .hydraulics), defined
# here so that a compiled model's catalogue has their rules and units without sympy.

#: The damping of a switched-off damper. Section 6.1 says only "a very low damping condition" and
#: prints no value. The model's default (about a tenth of c_f) is the code generator's assumption,
#: kept for the generated code and its tests; the study's vehicles 5 and 7 use the idealised limit,
#: zero (:data:`modelgen.thesis.vehicles.C_LOW_STUDY`): the switched-off damper transmits no force. With
#: it, vehicle 5's ten entries of Tables 6.1-6.2 are all within 1.6% of the printed values; the
#: effect of the choice is the measured ledger ``c_low_sensitivity`` (:mod:`modelgen.thesis.ledgers`).
C_LOW = ParameterSpec("c_low", 35.0, "N s/m", "nonnegative",
                      "on/off damper: damping when switched off (not given in the thesis; assumed)")

#: How much of the passive damper stays in parallel with the active damper (0 or 1 times c_f, c_r).
AD_PARALLEL = ParameterSpec("ad_parallel", 1.0, "1", "nonnegative",
                            "active damper: fraction of the passive damper kept in parallel (adopted: 1)")
#: How much of the passive damping force the active damper adds to the control law's desired force.
AD_PASSIVE_TARGET = ParameterSpec("ad_passive_target", 0.0, "1", "nonnegative",
                                  "active damper: fraction of c * rate added to the desired force (adopted: 0)")

#: The hydraulic parameters of the hydraulic vehicle (the docstring of :mod:`modelgen.symbolic.hydraulics` says why these values).
HYDRAULIC_SPECS = (
    ParameterSpec("p_s", 15e6, "Pa", "positive", "supply pressure"),
    ParameterSpec("p_0", 0.0, "Pa", "nonnegative", "return (sump) pressure"),
    ParameterSpec("beta", 1.5e9, "Pa", "positive", "effective bulk modulus of the oil"),
    ParameterSpec("V_1", 2.5e-4, "m^3", "positive", "volume of chamber 1 (extension side)"),
    ParameterSpec("V_2", 2.5e-4, "m^3", "positive", "volume of chamber 2"),
    ParameterSpec("A_p", 1.0e-3, "m^2", "positive", "piston area"),
    ParameterSpec("c_v", 2.925e-4, "m^2/(s Pa^0.5)", "positive", "valve coefficient c of eqs 5.1-5.4"),
    ParameterSpec("x_0", 1.0e-4, "m", "positive", "valve opening at the design operating point"),
    ParameterSpec("p_L0", 0.0, "Pa", "finite", "load pressure at the design operating point"),
)

"""7x7 Mamdani fuzzy controller for the damping increment Δb (Sect. 4.1, Eqs. 13-19).

Inputs are the force error e_f = f_e - f_d [N] and its rate ec_f = d e_f / dt [N/s];
the output is the damping increment Δb [N s/m] of the impedance law (Eq. 12).

* Fuzzification (Eq. 13): E = K_e e_f, C = K_ec ec_f with K_e = 3 / X_e and
  K_ec = 3 / X_ec, saturated to the fuzzy domain [-3, 3].
* Seven labels NB, NM, NS, ZO, PS, PM, PB with peaks c_j = -3 .. 3 and triangular
  membership functions of half-width 1 (Fig. 6): mu_j(z) = max(0, 1 - |z - c_j|).
  Because inputs are saturated first, NB and PB act as shoulders at the ends.
* Rules (Eqs. 14-15): 49 rules "IF e_f is A_r AND ec_f is A_c THEN Δb is B_rc",
  AND = min, rule table read from ``fuzzy_rules.yaml``.
* Defuzzification: the weighted average of consequent peaks (Eq. 17, default), or
  optionally the Mamdani area centroid (min implication, max aggregation).
* Scaling (Eqs. 18-19): Δb = K_b Δb* with K_b = Y_b / 3.

Rule table rationale (the paper's Table 1 was lost in extraction; this table is
designed from Sect. 4.2, Sect. 6.1 and Fig. 11). With E, C the label indices in
-3 .. 3, the consequent index is ``clamp(base(|E|) + a, -3, 3)`` with
``base = {0: +1, 1: -3, 2: -3, 3: -3}`` -- low damping while the error is large for
a fast approach, damping rising as the error shrinks towards zero to curb overshoot
near f_d. The rise is kept inside |E| < 1 (|e_f| < X_e / 3): in the closed loop the
fuzzy branch only has to carry the force to the PI band |e_f| <= eps, and earlier
damping slows that approach for nothing (closed-loop tuning with bases
{0: 2, 1: 0, 2: -2, 3: -3} and {0: 1, 1: -2, 2: -3, 3: -3} settle paper_6_1 in 0.425 s
and 0.185 s instead of 0.174 s; see ``fuzzy_rules.yaml`` and the README). The rate term
is ``a = -sign(E) * C`` (``a = |C|`` for E = 0), the rate at which the error is
converging: converging fast -> more damping (the derivative / braking action),
diverging -> less damping (respond quickly). The table is point-symmetric:
rule(E, C) = rule(-E, -C).

With the weighted average only the <= 2 nonzero memberships of each input matter, so a
call fires at most 4 rules and costs about a microsecond in plain Python.
:func:`weighted_average_inference` is that computation, written once for floats (one
LeafSystem call) and for (N,) arrays (the batch engine, with a flat rule table per run).
"""

import dataclasses
import functools
import math
import os
import pathlib

import numpy as np

from avic_drake.bounds import MAX_CENTROID_RESOLUTION
from avic_drake.control._array import Real
from avic_drake.errors import ConfigError
from avic_drake.yaml_strict import check_keys, parse, read_text

__all__ = [
    "DEFUZZIFICATION_METHODS",
    "LABELS",
    "FuzzyConfigError",
    "FuzzyDampingInference",
    "FuzzyParams",
    "default_rule_file",
    "load_rule_table",
    "membership",
    "weighted_average_inference",
]

#: Linguistic labels, in order of their peaks -3 .. 3 on the fuzzy domain (Fig. 6).
LABELS: tuple[str, ...] = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
#: Half-width of the fuzzy domain [-3, 3] (Eq. 13, Eq. 18).
DOMAIN: float = 3.0
#: Supported defuzzification methods of :class:`FuzzyParams`.
DEFUZZIFICATION_METHODS: tuple[str, ...] = ("weighted_average", "centroid")

_N = len(LABELS)
_PEAKS = np.arange(-3.0, 4.0)
_LABEL_INDEX = {name: j - 3 for j, name in enumerate(LABELS)}
_MIN_CENTROID_RESOLUTION = 101


#: The keys of a rule file, all required; any other key is an error.
RULE_FILE_KEYS = ("error_labels", "rate_labels", "rules")


class FuzzyConfigError(ConfigError):
    """Invalid fuzzy controller configuration (parameters or rule file)."""


#: The basic domains X_e, X_ec, Y_b lie in this range (in their own units): 5e-324 made
#: K = 3 / X infinite and the inference input NaN mid-run, 1e300 overflowed Δb.
FUZZY_RANGE_LIMITS = (1e-6, 1e9)


@dataclasses.dataclass(kw_only=True)
class FuzzyParams:
    """Fuzzy damping controller parameters (Sect. 4.1)."""

    # Basic domain of e_f, X_e [N]: K_e = 3 / X_e (Eq. 13). Must be > 0.
    error_range: float = 2.0
    # Basic domain of ec_f, X_ec [N/s]: K_ec = 3 / X_ec (Eq. 13). Must be > 0.
    rate_range: float = 2000.0
    # Basic domain of Δb, Y_b [N s/m]: K_b = Y_b / 3 (Eqs. 18-19). Must be > 0.
    output_range: float = 380.0
    # "weighted_average" (Eq. 17, default) or "centroid" (Mamdani area centroid).
    defuzzification: str = "weighted_average"
    # Rule table YAML; "" means the packaged default fuzzy_rules.yaml.
    rule_file: str = ""
    # Output-universe samples for the centroid option (>= 101).
    centroid_resolution: int = 601

    def validate(self) -> None:
        """Raise :class:`FuzzyConfigError` naming the field, its value and the rule broken."""
        for field, symbol in (
            ("error_range", "X_e"),
            ("rate_range", "X_ec"),
            ("output_range", "Y_b"),
        ):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise FuzzyConfigError(
                    f"fuzzy.{field} ({symbol}) must be a number > 0, got {value!r}"
                )
            if not math.isfinite(value):
                raise FuzzyConfigError(f"fuzzy.{field} ({symbol}) must be finite, got {value!r}")
            if value <= 0:
                raise FuzzyConfigError(f"fuzzy.{field} ({symbol}) must be > 0, got {value!r}")
            if not FUZZY_RANGE_LIMITS[0] <= value <= FUZZY_RANGE_LIMITS[1]:
                low, high = FUZZY_RANGE_LIMITS
                raise FuzzyConfigError(
                    f"fuzzy.{field} ({symbol}) must be in [{low:g}, {high:g}] (its gain 3 / "
                    f"{symbol} then stays finite in every inference), got {value!r}"
                )
        if self.defuzzification not in DEFUZZIFICATION_METHODS:
            choices = ", ".join(repr(m) for m in DEFUZZIFICATION_METHODS)
            raise FuzzyConfigError(
                f"fuzzy.defuzzification must be one of {choices}, got {self.defuzzification!r}"
            )
        if not isinstance(self.rule_file, (str, os.PathLike)):
            raise FuzzyConfigError(
                f"fuzzy.rule_file must be a path string ('' for the packaged default), "
                f"got {self.rule_file!r}"
            )
        res = self.centroid_resolution
        if (
            isinstance(res, bool)
            or not isinstance(res, (int, np.integer))
            or not _MIN_CENTROID_RESOLUTION <= res <= MAX_CENTROID_RESOLUTION
        ):
            raise FuzzyConfigError(
                f"fuzzy.centroid_resolution must be an integer in [{_MIN_CENTROID_RESOLUTION}, "
                f"{MAX_CENTROID_RESOLUTION}] (the (7, n) output grid; see avic_drake.bounds), "
                f"got {res!r}"
            )


def membership(z: float) -> np.ndarray:
    """Memberships of the 7 labels NB..PB at ``z`` (Fig. 6), shape (7,).

    ``z`` is saturated to [-3, 3] first, so NB and PB act as shoulders.
    """
    zc = min(max(float(z), -DOMAIN), DOMAIN)
    return np.maximum(0.0, 1.0 - np.abs(zc - _PEAKS))


def default_rule_file() -> pathlib.Path:
    """Path of the packaged default rule table ``fuzzy_rules.yaml``."""
    return pathlib.Path(__file__).with_name("fuzzy_rules.yaml")


def _check_labels(doc: dict, key: str, where: str) -> None:
    if key not in doc:
        raise FuzzyConfigError(f"{where}: missing key {key!r}")
    value = doc[key]
    if not isinstance(value, list) or tuple(value) != LABELS:
        raise FuzzyConfigError(
            f"{where}: {key} must be exactly [{', '.join(LABELS)}] in this order, got {value!r}"
        )


def load_rule_table(path: str | os.PathLike | None = None) -> np.ndarray:
    """Load the 49-rule table (Eqs. 14-15) from YAML.

    Returns a (7, 7) int array of consequent label indices in -3 .. 3 (label index - 3);
    rows are e_f labels NB..PB, columns ec_f labels NB..PB. ``None`` (or ``""``) loads
    the packaged default. Raises :class:`FuzzyConfigError` naming the file and problem.
    """
    p = default_rule_file() if path is None or str(path) == "" else pathlib.Path(path)
    # Read every time (a file edited between two loads is seen), parsed once per text: a
    # sweep validates every variant, each building the fuzzy controller, and the parse
    # cost ~13 ms a time under cProfile (1204 loads in a 400-variant sweep; the sweep took 12.5 s
    # before, 8.6 s after, unprofiled).
    text = read_text(p, error=FuzzyConfigError)
    return _parse_rule_table(str(p), text).copy()


@functools.lru_cache(maxsize=64)
def _parse_rule_table(path: str, text: str) -> np.ndarray:
    """The (7, 7) table of rule file ``path`` whose content is ``text`` (read-only; errors
    are raised every time, not cached)."""
    where = f"fuzzy rule file {path!r}"
    # Strict: UTF-8 text, no duplicate keys, no unknown keys (yaml_strict).
    doc = parse(text, path, error=FuzzyConfigError)
    check_keys(doc, RULE_FILE_KEYS, where, required=RULE_FILE_KEYS, error=FuzzyConfigError)
    _check_labels(doc, "error_labels", where)
    _check_labels(doc, "rate_labels", where)
    if "rules" not in doc:
        raise FuzzyConfigError(f"{where}: missing key 'rules'")
    rows = doc["rules"]
    if not isinstance(rows, list) or len(rows) != _N:
        n = len(rows) if isinstance(rows, list) else type(rows).__name__
        raise FuzzyConfigError(
            f"{where}: rules must be a list of {_N} rows (e_f labels NB..PB), got {n}"
        )
    table = np.zeros((_N, _N), dtype=int)
    for r, row in enumerate(rows):
        row_name = f"rules row {r + 1} (e_f {LABELS[r]})"
        if not isinstance(row, list) or len(row) != _N:
            n = len(row) if isinstance(row, list) else type(row).__name__
            raise FuzzyConfigError(
                f"{where}: {row_name} must have {_N} entries (ec_f labels NB..PB), got {n}"
            )
        for c, entry in enumerate(row):
            if not isinstance(entry, str) or entry not in _LABEL_INDEX:
                raise FuzzyConfigError(
                    f"{where}: unknown label {entry!r} in {row_name}, column {c + 1} "
                    f"(ec_f {LABELS[c]}); expected one of {', '.join(LABELS)}"
                )
            table[r, c] = _LABEL_INDEX[entry]
    table.flags.writeable = False
    return table


def _check_rule_array(rules: np.ndarray) -> np.ndarray:
    arr = np.asarray(rules)
    if arr.shape != (_N, _N):
        raise FuzzyConfigError(f"fuzzy rules array must have shape (7, 7), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise FuzzyConfigError("fuzzy rules array must hold integer label indices -3..3")
        arr = arr.astype(int)
    if arr.min() < -3 or arr.max() > 3:
        raise FuzzyConfigError(
            f"fuzzy rules array entries must be in -3..3, got range [{arr.min()}, {arr.max()}]"
        )
    return arr.astype(int)


#: Index of the last label pair (i, i + 1) an input can fall between.
_LAST_PAIR = _N - 2


def _split(z: float) -> tuple[int, float]:
    """Saturate ``z`` and return (i, t): label i has membership 1 - t, label i + 1 has t."""
    if z > DOMAIN:
        z = DOMAIN
    elif z < -DOMAIN:
        z = -DOMAIN
    elif z != z:  # NaN
        raise ValueError("fuzzy controller input is NaN")
    s = z + DOMAIN
    i = int(s)
    if i > _LAST_PAIR:
        i = _LAST_PAIR
    return i, s - i


def _split_array(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_split` elementwise: (int array, float array)."""
    if np.isnan(z).any():
        raise ValueError("fuzzy controller input is NaN")
    s = np.clip(z, -DOMAIN, DOMAIN) + DOMAIN
    i = np.minimum(s.astype(np.intp), _LAST_PAIR)
    return i, s - i


def weighted_average_inference(
    E: Real, C: Real, rules: list[float] | np.ndarray, row_offset: int | np.ndarray = 0
) -> Real:
    """Δb* in [-3, 3] from fuzzy-domain inputs E, C (saturated to [-3, 3]; Eqs. 14-17).

    ``rules`` is the rule table's consequent peaks flattened row-major (7 x 7, rows e_f
    labels): a list for float inputs, a float array for (N,) array inputs, where
    ``row_offset`` (an (N,) int array of multiples of 49) picks each run's table in a
    concatenation of tables. AND = min (Eq. 14), weighted average of peaks (Eq. 17).
    """
    # Saturation, label pair and the firing strengths of the <= 4 active rules, AND = min
    # (Eq. 14). The float branch inlines min: it is on the LeafSystem's per-step path.
    if isinstance(E, np.ndarray) or isinstance(C, np.ndarray):
        i, t = _split_array(np.asarray(E, dtype=float))
        j, u = _split_array(np.asarray(C, dtype=float))
        a0 = 1.0 - t
        b0 = 1.0 - u
        m00, m01 = np.minimum(a0, b0), np.minimum(a0, u)
        m10, m11 = np.minimum(t, b0), np.minimum(t, u)
    else:
        i, t = _split(E)
        j, u = _split(C)
        a0 = 1.0 - t
        b0 = 1.0 - u
        m00 = a0 if a0 < b0 else b0
        m01 = a0 if a0 < u else u
        m10 = t if t < b0 else b0
        m11 = t if t < u else u
    k = row_offset + i * 7 + j  # rules[k]: row i, column j of the 7 x 7 table
    # Eq. 17: weighted average of consequent peaks. The sum of strengths is >= 0.5.
    num = m00 * rules[k] + m01 * rules[k + 1] + m10 * rules[k + 7] + m11 * rules[k + 8]
    return num / (m00 + m01 + m10 + m11)


class FuzzyDampingInference:
    """Eqs. 13-19: quantise, fire 49 rules with min-AND, defuzzify, scale."""

    def __init__(self, params: FuzzyParams, rules: np.ndarray | None = None):
        """Validate ``params``; load the rule table from ``params.rule_file`` if ``rules`` is None.

        ``rules`` (optional) is a (7, 7) array of consequent indices -3..3 as returned
        by :func:`load_rule_table`.
        """
        params.validate()
        self.params = dataclasses.replace(params)
        table = load_rule_table(params.rule_file) if rules is None else _check_rule_array(rules)
        self._rules = table.copy()
        self._rules.setflags(write=False)
        self._rules_f = [[float(v) for v in row] for row in table]  # peaks B_i (Eq. 17)
        self._rules_flat = [float(v) for v in table.ravel()]  # row-major, for Eq. 17
        self._rules_array = table.astype(float).ravel()
        self._k_e = DOMAIN / float(params.error_range)
        self._k_ec = DOMAIN / float(params.rate_range)
        self._k_b = float(params.output_range) / DOMAIN
        self._centroid = params.defuzzification == "centroid"
        # Output universe and label membership matrix (7, n) for the centroid option.
        n = int(params.centroid_resolution)
        self._y = np.linspace(-DOMAIN, DOMAIN, n)
        self._dy = 2.0 * DOMAIN / (n - 1)
        self._out_mf = np.maximum(0.0, 1.0 - np.abs(self._y[None, :] - _PEAKS[:, None]))

    @property
    def rules(self) -> np.ndarray:
        """Read-only (7, 7) consequent indices -3..3 (rows e_f NB..PB, columns ec_f NB..PB)."""
        return self._rules

    @property
    def K_e(self) -> float:
        """Quantisation factor of e_f, K_e = 3 / X_e [1/N] (Eq. 13)."""
        return self._k_e

    @property
    def K_ec(self) -> float:
        """Quantisation factor of ec_f, K_ec = 3 / X_ec [s/N] (Eq. 13)."""
        return self._k_ec

    @property
    def K_b(self) -> float:
        """Scale factor of Δb, K_b = Y_b / 3 [N s/m] (Eq. 18)."""
        return self._k_b

    def quantise(self, e_f: float, ec_f: float) -> tuple[float, float]:
        """Eq. 13: (K_e e_f, K_ec ec_f), each saturated to [-3, 3]."""
        E = min(max(self._k_e * float(e_f), -DOMAIN), DOMAIN)
        C = min(max(self._k_ec * float(ec_f), -DOMAIN), DOMAIN)
        return E, C

    def normalised(self, E: float, C: float) -> float:
        """Δb* in [-3, 3] from fuzzy-domain inputs E, C (saturated to [-3, 3]; Eqs. 14-17)."""
        if not self._centroid:
            return weighted_average_inference(float(E), float(C), self._rules_flat)
        i, t = _split(float(E))
        j, u = _split(float(C))
        a0, a1 = 1.0 - t, t
        b0, b1 = 1.0 - u, u
        # Firing strengths of the <= 4 active rules, AND = min (Eq. 14).
        m00 = a0 if a0 < b0 else b0
        m01 = a0 if a0 < b1 else b1
        m10 = a1 if a1 < b0 else b0
        m11 = a1 if a1 < b1 else b1
        r0 = self._rules_f[i]
        r1 = self._rules_f[i + 1]
        # Mamdani: min implication, max aggregation (Eqs. 15-16), area centroid.
        strength = np.zeros(_N)
        for m, b in ((m00, r0[j]), (m01, r0[j + 1]), (m10, r1[j]), (m11, r1[j + 1])):
            k = int(b) + 3
            if m > strength[k]:
                strength[k] = m
        active = strength > 0.0
        agg = np.minimum(strength[active, None], self._out_mf[active]).max(axis=0)
        # Trapezoid rule on the uniform output universe.
        area = agg.sum() - 0.5 * (agg[0] + agg[-1])
        ya = self._y * agg
        moment = ya.sum() - 0.5 * (ya[0] + ya[-1])
        return float(moment / area)

    def __call__(self, e_f: float, ec_f: float) -> float:
        """Damping increment Δb = K_b Δb* [N s/m] (Eqs. 13-19)."""
        if not self._centroid:
            return self._k_b * weighted_average_inference(
                self._k_e * e_f, self._k_ec * ec_f, self._rules_flat
            )
        return float(self._k_b * self.normalised(self._k_e * e_f, self._k_ec * ec_f))

    @property
    def rules_flat(self) -> np.ndarray:
        """The consequent peaks, flattened row-major, shape (49,) (for the batch engine)."""
        return self._rules_array

    def surface(self, e_f: np.ndarray, ec_f: np.ndarray) -> np.ndarray:
        """Δb [N s/m] over broadcast arrays ``e_f`` [N], ``ec_f`` [N/s] (e.g. a meshgrid)."""
        e_b, ec_b = np.broadcast_arrays(np.asarray(e_f, dtype=float), np.asarray(ec_f, dtype=float))
        if np.isnan(e_b).any() or np.isnan(ec_b).any():
            raise ValueError("fuzzy controller input is NaN")
        if self._centroid:
            flat = [self(e, c) for e, c in zip(e_b.ravel(), ec_b.ravel(), strict=True)]
            return np.asarray(flat, dtype=float).reshape(e_b.shape)
        E = self._k_e * e_b.ravel()
        C = self._k_ec * ec_b.ravel()
        normalised = weighted_average_inference(E, C, self._rules_array)
        return (self._k_b * normalised).reshape(e_b.shape)

"""Units of UFF dataset 58 records: what a file states about its ordinate and abscissa, to SI.

Read by :func:`frfdd.io.read_uff`; see its module for the record layout.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from frfdd.dofs import COMPONENTS
from frfdd.errors import UFFError

__all__ = ["UFFError", "QUANTITY_CODES", "VALID_UNITS"]

#: UFF ordinate specific data type of each quantity (the denominator is 13, excitation force).
QUANTITY_CODES = {"receptance": 8, "mobility": 11, "accelerance": 12}
_CODE_QUANTITY = {v: k for k, v in QUANTITY_CODES.items()}


# # Units are read from record 8 (abscissa) and records 9/10 (ordinate numerator/denominator):
# specific data type (``*_spec_data_type``), unit label (``*_axis_units_lab``) and, for the
# "general" data type 1, the length/force/temperature exponents (``*_len_unit_exp``, …); and from
# a units dataset 164 before the record (length and force factors to SI).  A unit label, when
# stated, takes precedence over dataset 164; a file that states neither is taken to be SI.

G0 = 9.80665  #: standard gravity, m/s² per g
LBF = 4.4482216152605  #: N per pound-force
INCH, FOOT = 0.0254, 0.3048

_LENGTHS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "in": INCH, "ft": FOOT}
_ANGLES = {"rad": 1.0, "mrad": 1e-3, "deg": np.pi / 180}
_QUANTITY_TIME = {"receptance": "", "mobility": "/s", "accelerance": "/s^2"}
#: response unit → (quantity, rotational, factor to SI)
_RESPONSE_UNITS: dict[str, tuple[str, bool, float]] = {
    **{f"{u}{t}": (q, False, f) for u, f in _LENGTHS.items() for q, t in _QUANTITY_TIME.items()},
    **{f"{u}{t}": (q, True, f) for u, f in _ANGLES.items() for q, t in _QUANTITY_TIME.items()},
    "g": ("accelerance", False, G0),
}
#: excitation unit (lower case) → (moment, factor to SI)
_EXCITATION_UNITS: dict[str, tuple[bool, float]] = {
    "n": (False, 1.0), "kn": (False, 1e3), "lbf": (False, LBF), "kgf": (False, G0),
    "n*m": (True, 1.0), "nm": (True, 1.0), "kn*m": (True, 1e3), "lbf*in": (True, LBF * INCH),
    "in*lbf": (True, LBF * INCH), "lbf*ft": (True, LBF * FOOT), "ft*lbf": (True, LBF * FOOT),
}
VALID_UNITS = ("response " + ", ".join(_LENGTHS) + " (and /s, /s^2 of each), g, " + ", ".join(_ANGLES)
               + " (and /s, /s^2); excitation N, kN, lbf, kgf, N*m, kN*m, lbf*in, lbf*ft; as one label "
               "'<response>/<excitation>' (e.g. g/N, (m/s^2)/N) or as numerator and denominator labels")
_ABSCISSA_UNITS = {"hz": 1.0, "khz": 1e3, "rad/s": 1 / (2 * np.pi)}
_ABSCISSA_TYPES = {0: "unknown", 1: "general", 18: "frequency"}


class _Units164:
    """Length and force factors of a units dataset 164 (file unit = SI × factor)."""

    def __init__(self, length: float, force: float, where: str) -> None:
        self.length, self.force, self.where = length, force, where


def _units_164(record: dict, path: Path, k: int) -> _Units164:
    where = f"{path}, dataset {k}"
    try:
        length, force = float(record["length"]), float(record["force"])
    except (KeyError, TypeError, ValueError) as error:
        raise UFFError(f"{where}: units dataset 164 without usable length/force factors ({error})") from None
    if not (np.isfinite(length) and np.isfinite(force) and length > 0 and force > 0):
        raise UFFError(f"{where}: units dataset 164 has length factor {length:g} and force factor {force:g}; "
                       f"both must be positive")
    return _Units164(length, force, where)


def _stated(label) -> str | None:
    text = "" if label is None else str(label).strip()
    return None if text == "" or text.upper() == "NONE" else text


def _normalise(text: str) -> str:
    t = text.replace(" ", "").replace("²", "^2").replace("**", "^").replace("µ", "u").replace("μ", "u")
    t = t.replace("·", "*").replace(".", "*").replace("sec", "s")
    t = re.sub(r"s2(?![0-9])", "s^2", t)
    while t.startswith("(") and t.endswith(")") and _closing(t) == len(t) - 1:
        t = t[1:-1]
    return t


def _closing(text: str) -> int:
    """Index of the parenthesis closing the one at ``text[0]`` (-1 if unbalanced)."""
    depth = 0
    for j, c in enumerate(text):
        depth += (c == "(") - (c == ")")
        if depth == 0:
            return j
    return -1


def _response_unit(text: str, where: str, whole: str) -> tuple[str, bool, float]:
    unit = _RESPONSE_UNITS.get(_normalise(text))
    if unit is None:
        raise UFFError(f"{where}: ordinate unit {whole!r}: response {text!r} is not a unit frfdd can convert; "
                       f"valid: {VALID_UNITS}")
    return unit


def _excitation_unit(text: str, where: str, whole: str) -> tuple[bool, float]:
    unit = _EXCITATION_UNITS.get(_normalise(text).lower())
    if unit is None:
        raise UFFError(f"{where}: ordinate unit {whole!r}: excitation {text!r} is not a unit frfdd can convert; "
                       f"valid: {VALID_UNITS}")
    return unit


def _label_unit(record: dict, where: str) -> tuple[str, str | None, bool | None, bool, float] | None:
    """(unit text, quantity or None, rotational response or None, moment excitation, factor) from the labels."""
    num = _stated(record.get("ordinate_axis_units_lab"))
    den = _stated(record.get("orddenom_axis_units_lab"))
    if num is None and den is None:
        return None
    if num is None:  # only the excitation stated: the response is taken in SI
        moment, f_den = _excitation_unit(den, where, den)
        return f"(SI)/{den}", None, None, moment, 1.0 / f_den
    text = num if den is None else f"{num}/{den}"
    if den is None:
        head, slash, tail = _normalise(num).rpartition("/")
        if not slash or _normalise(tail).lower() not in _EXCITATION_UNITS:
            raise UFFError(f"{where}: ordinate unit {num!r} is not '<response>/<excitation>' and no denominator "
                           f"unit is stated; valid: {VALID_UNITS}")
        resp, den = head, tail
    else:
        resp = num
    q, rotational, f_num = _response_unit(resp, where, text)
    moment, f_den = _excitation_unit(den, where, text)
    return text, q, rotational, moment, f_num / f_den


def _general_exponents(record: dict, prefix: str, expected: tuple[tuple[int, int, int], ...], where: str,
                       what: str, needs: str = "an FRF") -> None:
    """Refuse a 'general' (type 1) record whose length/force/temperature exponents are not ``expected``."""
    found = tuple(int(record.get(f"{prefix}_{e}_unit_exp", 0) or 0) for e in ("len", "force", "temp"))
    if found != (0, 0, 0) and found not in expected:
        raise UFFError(f"{where}: {what} of general data type has length/force/temperature exponents {found}; "
                       f"{needs} needs {' or '.join(map(str, expected))}")


def _ordinate(record: dict, out: tuple[int, str], ref: tuple[int, str], units: _Units164 | None,
              asked: str | None, where: str) -> tuple[str, float]:
    """The FRF's quantity and the factor that brings its values to SI."""
    code = int(record.get("ordinate_spec_data_type", 0) or 0)
    denom = int(record.get("orddenom_spec_data_type", 0) or 0)
    if code not in _CODE_QUANTITY and code not in (0, 1):
        raise UFFError(f"{where}: ordinate specific data type {code} is not displacement (8), velocity (11), "
                       f"acceleration (12), or unknown/general (0/1) with a unit label")
    if denom not in (0, 1, 13):
        raise UFFError(f"{where}: ordinate denominator specific data type {denom} is not excitation force (13) "
                       f"or unknown/general (0/1); frfdd reads response/excitation FRFs only")
    rotational_out, moment_in = out[1] in COMPONENTS[3:], ref[1] in COMPONENTS[3:]
    if code == 1:
        _general_exponents(record, "ordinate", ((0, 0, 0),) if rotational_out else ((1, 0, 0),), where, "ordinate")
    if denom == 1:
        _general_exponents(record, "orddenom", ((1, 1, 0),) if moment_in else ((0, 1, 0),), where, "denominator")
    code_q = _CODE_QUANTITY.get(code)
    label = _label_unit(record, where)
    q = code_q
    if label is not None:
        text, label_q, label_rot, label_moment, factor = label
        if label_q is not None and code_q is not None and label_q != code_q:
            raise UFFError(f"{where}: ordinate specific data type {code} ({code_q}) but unit {text!r} is a "
                           f"{label_q}; the file contradicts itself")
        if label_rot is not None and label_rot != rotational_out:
            raise UFFError(f"{where}: unit {text!r} is {'an angular' if label_rot else 'a translational'} "
                           f"response but the response direction is {out[1]}")
        if label_moment != moment_in:
            raise UFFError(f"{where}: unit {text!r} has a {'moment' if label_moment else 'force'} excitation "
                           f"but the reference direction is {ref[1]}")
        q = q or label_q
    elif units is not None:  # dataset 164: file value = SI value × factor^exponent
        num_len = 0 if rotational_out else 1
        den_len = 1 if moment_in else 0
        factor = units.length ** (den_len - num_len) * units.force
    else:
        factor = 1.0
    if q is None:
        if asked is None:
            raise UFFError(f"{where}: the file states no quantity (ordinate specific data type {code}, no unit "
                           f"label); pass quantity= one of {sorted(QUANTITY_CODES)}")
        q = asked
    if asked is not None and q != asked:
        raise UFFError(f"{where}: the file holds {q} FRFs (ordinate specific data type {code}"
                       f"{', unit ' + repr(label[0]) if label else ''}) but quantity={asked!r} was asked for")
    return q, factor


def _abscissa_factor(record: dict, where: str) -> float:
    code = int(record.get("abscissa_spec_data_type", 0) or 0)
    if code not in _ABSCISSA_TYPES:
        raise UFFError(f"{where}: abscissa specific data type {code} is not frequency (18) or unknown/general "
                       f"(0/1); an FRF needs a frequency abscissa")
    text = _stated(record.get("abscissa_axis_units_lab"))
    if text is None:
        return 1.0
    factor = _ABSCISSA_UNITS.get(_normalise(text).lower())
    if factor is None:
        raise UFFError(f"{where}: abscissa unit {text!r} is not one of Hz, kHz, rad/s")
    return factor

"""Numbers as users write them: exact where the digits say so, numeric otherwise.

A description (TOML) or an imported file (URDF attribute strings) holds numbers as text. The
derivation wants two kinds of number:

* **exact** ones, where the user meant a "nice" value: a length or angle written as an integer,
  an angle written as a multiple of pi (``"-pi/2"``), and an angle whose written digits round
  to a multiple of 15 degrees (``1.5708``, ``-1.5707963267948966``, ``3.14159``, ``90.0`` in a
  degree field). Their sines and cosines are exact (0, 1/2, sqrt(2)/2, ...): a zero removes the
  terms it multiplies, which keeps the models as compact as the textbook's;
* **numeric** ones (SymPy Floats of the double value) for everything else, whose sines and
  cosines are evaluated once, to one Float each.

The functions here read one number from its text and say whether an angle was *snapped* to a
multiple of 15 degrees, so that the caller can report it.

The snapping rule
-----------------
Let ``v`` be the written value (read as an exact decimal), ``step`` 15 degrees in the field's
unit, ``A = k step`` the multiple of 15 degrees nearest ``v`` (exact) and ``h`` half a unit in
the last written digit (``h = 0.00005`` for ``1.5708``; ``0.05`` for ``90.0``). ``v`` is taken
as ``A`` when

1. ``v == A`` exactly (``90``, ``-45.0`` degrees; ``0``), or
2. ``A`` rounded to the written digits is ``v`` (``|v - A| <= h``) and those digits resolve the
   angle to :data:`SNAP_RESOLUTION` (5e-4 rad, about 0.03 degree) or finer (``h <=
   SNAP_RESOLUTION``): ``1.5708``, ``1.571``, ``3.14159``, ``0.785398``, but not ``1.57`` or
   ``3.14``, which stay numeric; or
3. ``|v - A| <= SNAP_TOLERANCE`` (1e-12 rad): a double computed from pi and printed in full
   (``1.5707963267948968``, one unit in the last place away from pi/2).

A multiple of pi other than a multiple of 15 degrees (``"5*pi/9"``) becomes numeric: its sine
and cosine have no short exact form, and a number keeps the emitted C free of ``M_PI``, which
C99 does not define.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, InvalidOperation, localcontext

import sympy as sp

#: Units of an angle field: "rad" (DH alpha and theta, URDF rpy) or "deg" (fields ``*_deg``).
ANGLE_UNITS = ("rad", "deg")
#: Coarsest resolution of the written digits (rad) at which rule 2 snaps: 1.571 snaps, 1.57 not.
SNAP_RESOLUTION = Decimal("5e-4")
#: Distance (rad) within which a fully printed double counts as the multiple of 15 degrees.
SNAP_TOLERANCE = Decimal("1e-12")
#: pi to 50 digits, for the exact comparisons (a double's 17 digits are far inside it).
_PI = Decimal("3.14159265358979323846264338327950288419716939937511")
#: An exact multiple of pi written as text: "pi", "-pi/2", "3*pi/4", "+ 5 * pi / 9".
_PI_MULTIPLE = re.compile(r"^\s*([+-])?\s*(?:(\d+)\s*\*\s*)?pi\s*(?:/\s*(\d+))?\s*$")
#: A decimal number as TOML, URDF and Python write it.
_DECIMAL = re.compile(r"^\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*$")


class NumberError(ValueError):
    """The text is not a number of the expected kind (the caller adds the field's name)."""


def _step(unit: str) -> Decimal:
    """15 degrees in ``unit``."""
    if unit == "deg":
        return Decimal(15)
    if unit == "rad":
        return _PI / 12
    raise ValueError(f"unit: expected one of {', '.join(ANGLE_UNITS)}, got {unit!r}")


def _decimal(text) -> Decimal:
    """The written value of ``text`` as an exact decimal (NumberError if it is not one)."""
    text = written(text)
    if not _DECIMAL.match(text):
        raise NumberError(f"not a finite decimal number: {text!r}")
    try:
        return Decimal(text.strip())
    except InvalidOperation:  # pragma: no cover - the pattern admits only decimals
        raise NumberError(f"not a finite decimal number: {text!r}") from None


def _numeric(value: Decimal) -> sp.Expr:
    """An integral value as an exact Integer, any other as the Float of its double."""
    if value == value.to_integral_value():
        return sp.Integer(int(value))
    return sp.Float(repr(float(value)), 17)


def snap(text, unit: str = "rad"):
    """The multiple of 15 degrees that ``text`` denotes by the module's rule, or None.

    Returns
    -------
    int or None
        ``k`` with the angle ``k * 15`` degrees, or None if the text does not snap.
    """
    value = _decimal(text)
    step = _step(unit)
    with localcontext() as context:
        context.prec = 60
        k = int((value / step).to_integral_value())
        exact = k * step
        if value == exact:
            return k
        exponent = value.as_tuple().exponent
        half_unit = Decimal(5).scaleb(exponent - 1)
        to_radians = Decimal(1) if unit == "rad" else _PI / 180
        distance = abs(value - exact)
        if distance <= half_unit and half_unit * to_radians <= SNAP_RESOLUTION:
            return k
        if distance * to_radians <= SNAP_TOLERANCE:
            return k
    return None


def angle(text, unit: str = "rad"):
    """An angle in radians from its text as written.

    Parameters
    ----------
    text : str, int or float
        The number as written in the file: ``"1.5708"``, ``"-1.5707963267948966"``, ``"90.0"``
        (with ``unit="deg"``), ``"0"``; or a multiple of pi, ``"-pi/2"``, ``"5*pi/9"`` (radians
        only). A :class:`WrittenFloat` (TOML read with ``parse_float=WrittenFloat``) gives its
        text; a plain float its shortest round-trip digits.
    unit : {"rad", "deg"}
        The unit the field is written in.

    Returns
    -------
    value : sympy.Expr
        The angle in radians: exact (``-pi/2``, ``pi/4``, ``0``) when the text is an integer
        multiple of 15 degrees or snaps to one (see the module docstring), else a Float.
    snapped : bool
        True when written digits were replaced by the exact angle (``1.5708`` -> ``pi/2``);
        False for a value that is already exact (``"-pi/2"``, ``90`` degrees, ``0``) or numeric.

    Raises
    ------
    NumberError
        The text is not a finite decimal number or multiple of pi.
    """
    if isinstance(text, str) and not isinstance(text, WrittenFloat):
        match = _PI_MULTIPLE.match(text)
        if match:
            if unit != "rad":
                raise NumberError(f"a multiple of pi is an angle in radians, not {unit}: {text!r}")
            sign, numerator, denominator = match.groups()
            if denominator is not None and int(denominator) == 0:
                raise NumberError(f"divides by zero: {text!r}")
            multiple = sp.Rational(int(numerator or 1) * 12, int(denominator or 1))
            if sign == "-":
                multiple = -multiple
            if multiple.is_Integer:
                return multiple * sp.pi / 12, False
            # Not a multiple of 15 degrees: numeric (see the module docstring).
            return sp.Float(float(multiple * sp.pi / 12), 17), False
    value = _decimal(text)
    k = snap(text, unit)
    if k is not None:
        step = _step(unit)
        return sp.Integer(k) * sp.pi / 12, value != k * step
    radians = value if unit == "rad" else value * _PI / 180
    if radians == 0:
        return sp.Integer(0), False
    # An angle is never kept as an exact integer: sin(1) would stay a symbol in every formula.
    return sp.Float(repr(float(radians)), 17), False


def length(text):
    """A length (m), or any other non-angular number, from its text as written.

    Parameters
    ----------
    text : str, int or float
        The number as written: ``"0.4318"``, ``"1e-3"``, ``"0"`` (see :func:`angle`).

    Returns
    -------
    sympy.Expr
        An exact Integer when the value is integral (``0``, ``1.0``), else the Float of its
        double (printed with the shortest round-trip digits).

    Raises
    ------
    NumberError
        The text is not a finite decimal number.
    """
    return _numeric(_decimal(text))


class WrittenFloat(float):
    """A float that keeps the text it was written with: ``tomllib.loads(s,
    parse_float=WrittenFloat)`` gives floats that behave as floats everywhere and still hold
    their digits (``WrittenFloat("1.5708").text == "1.5708"``) for :func:`angle`."""

    def __new__(cls, text):
        value = super().__new__(cls, text)
        value.text = str(text)
        return value


def written(value) -> str:
    """The text of a number as written: a :class:`WrittenFloat`'s text, a str itself, an int's
    digits, or the shortest round-trip digits of any other float."""
    if isinstance(value, WrittenFloat):
        return value.text
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, bool):
        raise NumberError(f"expected a number, got {value!r}")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise NumberError(f"not a finite decimal number: {value!r}")
        return repr(value)
    raise NumberError(f"expected a number, got {type(value).__name__} {value!r}")

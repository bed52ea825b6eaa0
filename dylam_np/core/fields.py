"""What is valid: the ranges of ``PPOConfig`` and ``DDPGConfig``, declared once per field and
checked by one function, ``validate``. It raises ``ValueError``; the command line
(``runs/run_config.py``) turns it into its one-line error before writing anything.

Fields
------
A field is declared with ``param(default, valid)``; ``valid`` is the range exactly as the
error message prints it: an interval ``"[0, 1]"``, ``"(0, 1]"`` or a bound ``"> 0"``,
``">= 1"``. ``choices=`` lists a string field's values; ``none=True`` admits None. The kind
of value follows the field's annotation:

=========  ==================================================================
``float``  a finite real number (not a bool); infinity too where the range is ``(lo, inf]``
``int``    an integer (not a bool; ``4.0`` is not an integer)
``bool``   True or False
``str``    one of ``choices``
``tuple``  hidden widths: one or more positive integers (stored as a tuple)
=========  ==================================================================

What relates two fields is a function in the class's ``relations``, taking the config and
returning a one-line message, or a false value when all is well; they run once every field
is valid. ``AgentConfig.__post_init__`` calls ``validate``, so a library user gets the same
``ValueError`` as the command line.
"""
import dataclasses
import math
import numbers
import re

import numpy as np

DTYPES = ("float32", "float64")
_BOUND = re.compile(r"^(>=|>)\s*(-?[0-9.e+-]+)$")
_INTERVAL = re.compile(r"^([\[(])\s*(-?[0-9.e+-]+),\s*(-?[0-9.e+-]+|inf)\s*([\])])$")


def param(default, valid=None, *, choices=None, none=False):
    """A dataclass field with its valid values (see the module docstring)."""
    if valid is not None and not (_BOUND.match(valid) or _INTERVAL.match(valid)):
        raise ValueError(f"cannot read the range {valid!r}")
    return dataclasses.field(default=default,
                             metadata={"valid": valid, "choices": choices, "none": none})


def _in_range(value, valid):
    """Whether the number ``value`` is in the range ``valid`` (``param``'s notation)."""
    if valid is None:
        return True
    m = _BOUND.match(valid)
    if m:
        op, bound = m.group(1), float(m.group(2))
        return value >= bound if op == ">=" else value > bound
    left, lo, hi, right = _INTERVAL.match(valid).groups()
    lo, hi = float(lo), float(hi)
    return ((lo <= value if left == "[" else lo < value)
            and (value <= hi if right == "]" else value < hi))


def _admits_inf(valid):
    """Whether a range written ``(lo, inf]`` admits infinity (no other range does)."""
    return bool(valid) and valid.replace(" ", "").endswith(",inf]")


def _describe(kind, valid, choices, none):
    """What a field accepts, as the error message says it."""
    where = "" if valid is None else f" in {valid}" if valid[0] in "[(" else f" {valid}"
    text = {bool: "true or false", str: f"one of {choices}",
            tuple: "one or more positive integers (hidden widths)",
            int: f"an integer{where}",
            float: f"a {'' if _admits_inf(valid) else 'finite '}number{where}"}[kind]
    return text + (", or None" if none else "")


def _checked(name, kind, meta, value):
    """``value``, normalised (widths as a tuple of ints), or ``ValueError``."""
    valid, choices, none = meta.get("valid"), meta.get("choices"), meta.get("none", False)
    if value is None and none:
        return None
    ok = False
    if kind is bool:
        ok = isinstance(value, (bool, np.bool_))
    elif kind is str:
        ok = isinstance(value, str) and (choices is None or value in choices)
    elif kind is tuple:
        ok = (isinstance(value, (tuple, list)) and len(value) > 0 and all(
            isinstance(h, numbers.Integral) and not isinstance(h, (bool, np.bool_)) and h >= 1
            for h in value))
        value = tuple(int(h) for h in value) if ok else value
    elif kind is int:
        ok = (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
              and _in_range(value, valid))
        value = int(value) if ok else value
    elif kind is float:
        ok = (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
              and (math.isfinite(value) or (value == math.inf and _admits_inf(valid)))
              and _in_range(value, valid))
    if not ok:
        if kind is float and valid and valid[0] in "[(" and isinstance(value, numbers.Real):
            raise ValueError(f"{name} must be in {valid}, got {value!r}")
        raise ValueError(f"{name} must be {_describe(kind, valid, choices, none)}, "
                         f"got {value!r}")
    return value


def field_kind(f):
    """The kind of a dataclass field (``float``, ``int``, ``bool``, ``str``, ``tuple``)."""
    kinds = {"float": float, "int": int, "bool": bool, "str": str, "tuple": tuple}
    return kinds.get(f.type if isinstance(f.type, str) else getattr(f.type, "__name__", ""))


def validate(config):
    """Check every field of ``config`` against its ``param`` declaration, normalise it, then
    check the class's ``relations``; ``ValueError`` naming the first bad value."""
    for f in dataclasses.fields(config):
        kind = field_kind(f)
        if kind is not None:
            setattr(config, f.name, _checked(f.name, kind, f.metadata, getattr(config, f.name)))
    for relation in getattr(config, "relations", ()):
        message = relation(config)
        if message:
            raise ValueError(message)



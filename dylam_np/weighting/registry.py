"""The weighting methods ``--weighting NAME`` can name, and their parameters.

A method is one class decorated with ``@register``. Besides the weighter's interface
(``n``, ``weights``, ``add_episode``, ``update``, ``pop_range_updates``, ``state_dict``,
``check_state_dict``, ``load_state_dict``; ``StaticWeights`` is the smallest example) it
declares, as class attributes:

* ``name``: its ``--weighting`` name; ``about``: one line for ``--help`` (the paper it
  follows, and where it departs from it);
* ``options``: the run settings it reads, among ``ranges``, ``tau``, ``queue_len``,
  ``floor`` and ``weights`` (the command line refuses the others' flags with it);
* ``params``: its own parameters, ``{name: (default, low, high)}`` with ``low < value <=
  high``, set with ``--param NAME=VALUE`` and saved in ``config.json``'s ``params``;
* ``scalar_reward``: for a method that trains on one scalar reward instead of the vector,
  which: ``"original"`` (the environment's own) or ``"sum"`` (the components' sum); None
  (the default) for a method that weights the components (``vector`` is then True);
* ``auto_ranges``: whether ``--ranges auto`` applies;
* ``from_config(config)``: the weighter of a resolved configuration.

The command line, ``--dry-run``, the presets' departures and the figures read only this table,
so a new method is one module in this package (found by ``__init__.py``) and its test.
``register`` refuses a class that would silently drop a parameter: every ``from_config`` here
passes ``params`` on to ``__init__``, which must take each one.
"""
import inspect
import math

METHODS = {}


def register(cls):
    """Class decorator: make ``cls`` a ``--weighting`` choice under ``cls.name``."""
    for attr in ("name", "about", "from_config"):
        if not hasattr(cls, attr):
            raise TypeError(f"a weighting method needs {attr!r}; {cls.__name__} has none")
    if cls.name in METHODS:
        raise ValueError(f"two weighting methods are named {cls.name!r}")
    cls.options = tuple(getattr(cls, "options", ()))
    cls.params = dict(getattr(cls, "params", {}))
    cls.scalar_reward = getattr(cls, "scalar_reward", None)
    if cls.scalar_reward not in (None, "original", "sum"):
        raise ValueError(f"{cls.__name__}.scalar_reward must be None, 'original' or 'sum', "
                         f"got {cls.scalar_reward!r}")
    cls.vector = cls.scalar_reward is None
    init = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is p.VAR_KEYWORD for p in init.values())
    dropped = [k for k in cls.params if k not in init and not takes_any]
    if dropped:
        raise TypeError(f"weighting method {cls.name!r} declares the parameter {dropped[0]!r}, "
                        f"but {cls.__name__}.__init__ takes no such argument; from_config "
                        "passes every parameter to __init__")
    cls.auto_ranges = getattr(cls, "auto_ranges", False)
    METHODS[cls.name] = cls
    return cls


def method(name):
    """The class registered as ``name``; ``ValueError`` naming the choices otherwise."""
    if name not in METHODS:
        raise ValueError(f"unknown weighting {name!r}; choose one of {', '.join(sorted(METHODS))}")
    return METHODS[name]


def param_values(name, given=None):
    """``name``'s parameters: its defaults, overridden by ``given`` (``{key: number}``);
    ``ValueError`` for a key it has not or a value outside its range."""
    cls = method(name)
    values = {k: spec[0] for k, spec in cls.params.items()}
    for key, value in (given or {}).items():
        if key not in cls.params:
            known = ", ".join(sorted(cls.params)) or "none"
            raise ValueError(f"--weighting {name} has no parameter {key!r} (its parameters: "
                             f"{known})")
        _, low, high = cls.params[key]
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)
                                           and low < value <= high):  # True is no number
            raise ValueError(f"{name}'s {key} must be in ({low:g}, {high:g}], got {value!r}")
        values[key] = float(value)
    return values

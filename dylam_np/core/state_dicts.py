"""Checks of a saved state, what every ``load_state_dict`` runs before it assigns anything.

Each raises a ``ValueError`` of one line naming the entry (``where``: a "/" path, as the
entry's key in the .npz ``core.nn.save_state`` writes) and what it should be, and changes
nothing; ``check_parts`` walks a nested state with one check per key.
"""
import numpy as np


def _brief(value):
    return " ".join(str(value).split())[:30]


def join_key(where, key):
    return f"{where}/{key}" if where else str(key)


def check_parts(state, checks, where=""):
    """``checks[key](state[key], path)`` for each key of ``checks``: ``ValueError`` if
    ``state`` is not a dict or lacks one."""
    if not isinstance(state, dict):
        raise ValueError(f"{where or 'the state'} is a {type(state).__name__}, expected a "
                         f"dict of {', '.join(checks)}")
    for key, check in checks.items():
        if key not in state:
            raise ValueError(f"{join_key(where, key)} is missing from the state")
        check(state[key], join_key(where, key))


def check_array(value, where, shape, kinds="fiu", finite=False):
    """``value`` as an array: ``ValueError`` unless its dtype kind is in ``kinds`` and its
    shape is ``shape`` (a None entry: any length)."""
    try:
        arr = np.asarray(value)
    except ValueError:
        raise ValueError(f"{where} is not an array") from None
    if arr.dtype.kind not in kinds:
        raise ValueError(f"{where} holds {arr.dtype}, expected numbers")
    if arr.ndim != len(shape) or any(n is not None and a != n for a, n in zip(arr.shape, shape)):
        want = str(tuple("n" if n is None else n for n in shape)).replace("'", "")
        raise ValueError(f"{where} has shape {arr.shape}, expected {want}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{where} holds a NaN or infinite value")
    return arr


def check_int(value, where, low=0, high=None):
    """``int(value)``: ``ValueError`` unless it is an integer in ``[low, high]``."""
    arr = np.asarray(value)
    if arr.shape != () or arr.dtype.kind not in "iu" or arr < low or (high is not None
                                                                      and arr > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{where} is {_brief(value)}, expected an integer {bound}")
    return int(arr)


def check_real(value, where, low=-np.inf, above=False):
    """``float(value)``: ``ValueError`` unless it is a finite number ``>= low`` (``> low``
    with ``above``)."""
    arr = np.asarray(value)
    if (arr.shape != () or arr.dtype.kind not in "iuf" or not np.isfinite(arr)
            or arr < low or (above and arr == low)):
        bound = "" if low == -np.inf else f" {'>' if above else '>='} {low}"
        raise ValueError(f"{where} is {_brief(value)}, expected a finite number{bound}")
    return float(arr)


def check_flag(value, where):
    """``ValueError`` unless ``value`` is true or false."""
    if np.asarray(value).shape != () or np.asarray(value).dtype.kind != "b":
        raise ValueError(f"{where} is {_brief(value)}, expected true or false")


def check_rng(bit_generator, state, where):
    """``ValueError`` unless ``state`` can be the state of a ``bit_generator`` like this one."""
    try:
        type(bit_generator)().state = state
    except (ValueError, TypeError, KeyError) as e:
        raise ValueError(f"{where} is not a {type(bit_generator).__name__} state "
                         f"({type(e).__name__}: {' '.join(str(e).split())[:60]})") from None


def check_seed(counters, where, seed):
    """The seed a checkpoint's agent was built with (``counters/seed``, any integer >= 0 as
    the command line takes it, however large) must be ``seed``: ``ValueError`` naming the
    other run's seed otherwise. A checkpoint without one (PPO's, before it stored its seed)
    is accepted: nothing tells whose it is."""
    if not isinstance(counters, dict):
        raise ValueError(f"{where} is a {type(counters).__name__}, expected a dict")
    if "seed" not in counters:
        return
    value = counters["seed"]
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iu":
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{where}/seed is {_brief(value)}, expected an integer >= 0")
    if int(value) != seed:
        raise ValueError(f"{where}/seed is {int(value)}, this agent's is {seed}: the "
                         "checkpoint of another run")

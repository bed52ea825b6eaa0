"""What every weighting method checks of what it is given, each a one-line ``ValueError``:
vectors of per-component numbers (``as_vector``), ranges ``[R_min, R_max]``, the reward queue's
length ``E``, DyLam's floor, and the entries of a saved state. A method of one file imports
them from here."""
import numpy as np

from ..core.state_dicts import check_array


def as_vector(name, value, n=None):
    """``value`` as a new 1-D float array of ``n`` (any, if None) finite numbers, or a one-line
    ``ValueError`` naming ``name``."""
    arr = np.array(value, dtype=np.float64)  # a copy: callers may reuse their array
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got {value!r}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have {n} components, got {arr.size}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def config_values(config, name, *keys):
    """The entries ``keys`` of a resolved run configuration (``config.json``'s), or a one-line
    ``ValueError`` naming those it lacks: what ``from_config`` reads, which the command line
    always fills in."""
    if not isinstance(config, dict):
        raise ValueError(f"--weighting {name}: the configuration is a {type(config).__name__}, "
                         f"expected a dict with {', '.join(keys)}")
    missing = [k for k in keys if k not in config]
    if missing:
        raise ValueError(f"--weighting {name}: the configuration has no "
                         f"{', '.join(repr(k) for k in missing)} (from_config reads "
                         f"{', '.join(keys)}; a run's config.json holds each)")
    return [config[k] for k in keys]


def finite_vector(n):
    """A check of a state entry (``core.state_dicts.check_parts``): ``n`` finite numbers."""
    return lambda value, where: check_array(value, where, (n,), finite=True)


def check_ranges(r_min, r_max):
    """``(r_min, r_max)`` as arrays, or a one-line ``ValueError``: finite, as many of each,
    every ``R_max`` above its ``R_min`` (Eq. 4.6 divides by the width)."""
    r_min = as_vector("r_min", r_min)
    r_max = as_vector("r_max", r_max)
    if r_min.size != r_max.size:
        raise ValueError(f"r_min has {r_min.size} components ({r_min.tolist()}) but r_max "
                         f"has {r_max.size} ({r_max.tolist()})")
    bad = np.flatnonzero(r_max <= r_min)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"component {i}: r_max ({r_max[i]}) must be greater than "
                         f"r_min ({r_min[i]})")
    return r_min, r_max


def check_queue_len(queue_len):
    """``queue_len`` as an int, or a one-line ``ValueError`` unless it is an integer >= 1."""
    if int(queue_len) != queue_len or queue_len < 1:
        raise ValueError(f"queue_len must be an integer >= 1, got {queue_len!r}")
    return int(queue_len)


def check_rows(value, where, n, most):
    """A state entry of at most ``most`` episodes of ``n`` finite returns (``ValueError``)."""
    rows = check_array(value, where, (None, n), finite=True)
    if len(rows) > most:
        raise ValueError(f"{where} holds {len(rows)} episodes, more than {most}")


def check_floor(floor, n):
    """``floor`` as a float, or a one-line ``ValueError`` unless it is in [0, 1/N)."""
    if not (np.isfinite(floor) and 0.0 <= floor * n < 1.0):
        raise ValueError(f"floor must be in [0, 1/N) = [0, {1.0 / n:.4g}), got {floor!r}")
    return float(floor)

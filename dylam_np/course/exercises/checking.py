"""How the exercises' checkers (``course/exercises/``) compare a student's code with the reference.

``run_cases`` calls the student's function and the reference on each case's inputs (the
reference on copies) and raises ``ExerciseError`` at the first problem, with one line:
``"<check> failed on case k of n (<label>): <what>"``, where ``<what>`` is an exception the
function raised, an input it changed, a wrong number of outputs, or the first output that
differs: its type, its shape, or its first wrong entry (index, expected, got, abs and rel
error, how many entries differ). Entries agree when ``|got - expected| <= ATOL + RTOL
|expected|``; a NaN never does. An output that is minus the expected one everywhere says so
(a sign flip).

When the answer is wrong, a checker can name the slip: ``slip_hint`` holds the outputs of the
known wrong variants of the exercise (the literal Eq. 4.5, the printed ``- eps``, ...),
computed on the same inputs, and returns what to say about the one the answer matches
(``run_cases(..., slips=...)`` does it for every case). A variant that agrees with the
reference on a case is skipped there, so a right answer is never given a slip.
"""
import copy
import warnings

import numpy as np

RTOL, ATOL = 1e-8, 1e-10  # |got - expected| <= ATOL + RTOL |expected| for every entry


#: Slips that more than one chapter names, in the same words (ch2's and ch4's checkers, the capstone's).
SURROGATE_MIN_MAX = ("min instead of max (max instead of min, written as the objective): the loss "
                     "-L^CLIP is the mean of max(-Rhat r, -Rhat clip(r, 1 - eps, 1 + eps)); PPO's "
                     "objective keeps the smaller of r Rhat and clip(r, 1 - eps, 1 + eps) Rhat, a "
                     "pessimistic bound, and the min of the negated terms keeps the optimistic one")
NORMALISED_BEFORE_WEIGHTING = ("the advantages normalised before weighting: the project weights "
                               "first, Rhat = sum_i lam_i A_i, then normalises Rhat over the "
                               "minibatch as scalar PPO does (docs/errata.md entry 7)")


class ExerciseError(AssertionError):
    """A student's code disagrees with the reference; the one-line message says how."""


def _at(idx):
    return "[" + ", ".join(str(int(i)) for i in idx) + "]" if len(idx) else ""


def mismatch(name, expected, got, rtol, atol):
    """None if ``got`` matches ``expected``; else one phrase saying how it differs."""
    exp = np.asarray(expected, dtype=np.float64)
    if exp.ndim == 0:
        if isinstance(got, np.ndarray) and got.shape == ():
            got = got[()]
        if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, float, np.number)):
            return f"{name} is a {type(got).__name__}, expected a number"
    elif not isinstance(got, np.ndarray):
        return f"{name} is a {type(got).__name__}, expected a NumPy array of shape {exp.shape}"
    elif got.shape != exp.shape:
        return f"{name} has shape {got.shape}, expected {exp.shape}"
    got = np.asarray(got)
    if got.dtype.kind not in "fiu":
        return f"{name} holds {got.dtype}, expected floating-point numbers"
    got = got.astype(np.float64)
    with np.errstate(invalid="ignore"):
        err = np.abs(got - exp)
        bad = ~(err <= atol + rtol * np.abs(exp))  # a NaN is bad too
    if not bad.any():
        return None
    idx = tuple(np.argwhere(bad)[0])
    e, g = float(exp[idx]) + 0.0, float(got[idx]) + 0.0  # + 0.0: no -0 in the message
    if not np.isfinite(g):
        what = f"is {g}, expected {e:.10g}"
    else:
        rel = f", rel error {abs(g - e) / abs(e):.3g}" if e else ""
        what = f"is wrong: expected {e:.10g}, got {g:.10g} (abs error {abs(g - e):.3g}{rel})"
    count = f"; {int(bad.sum())} of {bad.size} entries differ" if bad.size > 1 else ""
    with np.errstate(invalid="ignore"):
        flipped = (np.all(np.abs(got + exp) <= atol + rtol * np.abs(exp))
                   and np.any(np.abs(exp) > atol))
    flip = "; every entry is minus the expected one: a sign flip" if flipped else ""
    return f"{name}{_at(idx)} {what}{count}{flip}"


def matches(names, expected, got, rtol=RTOL, atol=ATOL):
    """Whether the outputs ``got`` agree with ``expected`` (one per name), as the checkers
    compare them."""
    if len(names) > 1:
        if not isinstance(got, (tuple, list)) or len(got) != len(names):
            return False
    else:
        expected, got = (expected,), (got,)
    return all(mismatch(n, e, g, rtol, atol) is None for n, e, g in zip(names, expected, got))


def slip_hint(names, expected, got, slips):
    """What to add to a failure's message: " (<what>)" for the first ``(outputs, what)`` of
    ``slips`` whose outputs the answer ``got`` has while the reference's ``expected`` differs
    from them; "" if the answer is none of the known slips."""
    for outputs, what in slips:
        if not matches(names, expected, outputs) and matches(names, outputs, got):
            return f" ({what})"
    return ""


def unchanged(where, args, kept):
    """ExerciseError if the call changed an input array (``kept`` holds copies)."""
    for name, value in args.items():
        if not isinstance(value, np.ndarray) or np.array_equal(value, kept[name]):
            continue
        before = kept[name]
        if value.shape != before.shape:
            change = f"its shape went from {before.shape} to {value.shape}"
        else:
            idx = tuple(np.argwhere(value != before)[0])
            was, now = (bool(v) if v.dtype == bool else f"{v:.10g}"
                        for v in (before[idx], value[idx]))
            change = f"{name}{_at(idx)} was {was}, is now {now}"
        raise ExerciseError(f"{where}: your code changed its input {name} ({change}); work on "
                            "a copy (x = x.copy()) or build new arrays")


def call_checked(where, fn, args):
    """``fn(*args.values())``; ExerciseError if it raises or changes one of its inputs."""
    kept = copy.deepcopy(args)
    try:
        out = fn(*args.values())
    except Exception as exc:  # the student's bug, reported as the checker's one line
        text = str(exc).strip().splitlines()
        raise ExerciseError(f"{where}: your code raised {type(exc).__name__}"
                            f"{': ' + text[0] if text else ''}") from exc
    unchanged(where, args, kept)
    return out


def compare_outputs(where, names, expected, got, rtol=RTOL, atol=ATOL):
    """ExerciseError unless the outputs ``got`` match ``expected`` (one per name)."""
    if len(names) > 1:
        if not isinstance(got, (tuple, list)) or len(got) != len(names):
            what = f"{len(got)} values" if isinstance(got, (tuple, list)) else \
                f"a {type(got).__name__}"
            raise ExerciseError(f"{where}: your function returned {what}, expected a tuple "
                                f"({', '.join(names)})")
    else:
        expected, got = (expected,), (got,)
    for name, e, g in zip(names, expected, got):
        problem = mismatch(name, e, g, rtol, atol)
        if problem:
            raise ExerciseError(f"{where}: {problem}")


def run_cases(check, fn, cases, reference, names, rtol=RTOL, atol=ATOL, slips=None):
    """Compare ``fn`` with ``reference`` on ``cases``, a list of ``(label, {arg: value})``;
    on a mismatch, name the slip of ``slips(**args)`` (``[(outputs, what)]``) it matches."""
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    for k, (label, args) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        expected = reference(*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        try:
            compare_outputs(where, names, expected, got, rtol, atol)
        except ExerciseError as err:
            if slips is None:
                raise
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a variant's std of one row, say
                hint = slip_hint(names, expected, got, slips(**copy.deepcopy(args)))
            raise ExerciseError(f"{err}{hint}") from None
    return f"{check}: passed on {len(cases)} random cases"


def method_of(where, obj, name):
    """``obj.name``, a method; ExerciseError if the student's class has none."""
    method = getattr(obj, name, None)
    if not callable(method):
        raise ExerciseError(f"{where}: your class has no method {name}()")
    return method


#: Each checker's name -> the library code, wrapped to the student's signature, that it compares
#: with; every chapter's module adds its own.
REFERENCES = {}

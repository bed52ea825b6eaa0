"""The command line's options: ``train_parser`` (``python -m dylam_np.train``'s options and help,
written from the presets and the weighting registry), the argparse pieces every command shares
(``ArgumentParser``, whose errors are one line with exit code 2, ``report``, and the typed
arguments ``positive_int``, ``seed_int``, ``nonblank``, ``queue_len``), and the readers of option
text (``parse_floats``, ``parse_names``, ``parse_ranges``, ``parse_set``, ``parse_params``):
each turns text into values and raises a one-line ``ValueError``; the values' own ranges are
the dataclasses' and the weighting methods' to check.
"""
import argparse
import dataclasses
import math
import re
import sys
import textwrap

import numpy as np

from ..core.fields import field_kind
from ..weighting import METHODS
from .errors import UsageError
from .presets import PRESETS, option_help, preset_lines


def parse_floats(text, what):
    """``"0.1,0.2"`` -> ``[0.1, 0.2]``."""
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"{what} must be comma-separated numbers, got {text!r}") from None


NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


def parse_names(text, n):
    """``--names``' ``"fuel,speed,goal"`` -> ``["fuel", "speed", "goal"]``, or a one-line
    ``ValueError``: ``n`` names, each non-empty and of letters, digits, ``_ . -`` (they
    become CSV columns, ``return_<name>``), none twice."""
    names = [x.strip() for x in text.split(",")]
    if len(names) != n:
        raise ValueError(f"--names gives {len(names)} names but the reward has {n} components: "
                         f"{text!r}")
    for name in names:
        if not NAME.match(name):
            raise ValueError(f"--names: {name!r} is not a name of letters, digits, '_', '.' and "
                             f"'-' (in {text!r})")
    twice = sorted({x for x in names if names.count(x) > 1})
    if twice:
        raise ValueError(f"--names: {', '.join(map(repr, twice))} given twice; each component "
                         f"needs its own name (in {text!r})")
    return names


def parse_ranges(text):
    """``"-1:0,0:1"`` -> ``([-1, 0], [0, 1])``, the (r_min, r_max) lists (``DyLam``
    checks that they are finite and not inverted)."""
    r_min, r_max = [], []
    for item in text.split(","):
        try:
            lo, hi = (float(x) for x in item.split(":"))
        except ValueError:
            raise ValueError(f"--ranges: each range must be lo:hi, got {item!r} in {text!r}") \
                from None
        r_min.append(lo)
        r_max.append(hi)
    return r_min, r_max


def parse_set(items, config_class):
    """``--set``'s ``["actor_lr=3e-4", "critic_hidden=128,128"]`` -> typed values for
    ``config_class`` (``parse_value`` reads each); ``ValueError`` with the command line's
    message for a malformed item, an unknown field or a key given twice."""
    fields = {f.name: f for f in dataclasses.fields(config_class)}
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        if key not in fields:
            raise ValueError(f"--set: {config_class.__name__} has no field {key!r}; valid: "
                             + ", ".join(sorted(fields)))
        if key in values:
            raise ValueError(f"--set {key} is given twice (again as {item!r}); give it once")
        try:
            values[key] = parse_value(fields[key], text)
        except ValueError as e:
            raise ValueError(f"--set {key}: {e}") from None
    return values


def parse_params(items):
    """``--param``'s ``["temperature=2"]`` -> ``{"temperature": 2.0}``; ``ValueError`` with
    the command line's message for a malformed item, a value that is not a finite number or
    a key given twice (which keys a method has is ``weighting.param_values``'s to check)."""
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--param expects KEY=VALUE, got {item!r}")
        if key in values:
            raise ValueError(f"--param {key} is given twice (again as {item!r}); give it once")
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not np.isfinite(value):
            raise ValueError(f"--param {key}: expected a finite number, got {text!r}")
        values[key] = value
    return values


def parse_value(f, text):
    """The command line's text for the dataclass field ``f``: widths as comma-separated
    positive integers, bools as true/false (or 1/0), ``none`` where the field admits None;
    ``ValueError`` saying what was expected. The ranges are ``validate``'s to check."""
    kind, word = field_kind(f), text.strip().lower()
    if word == "none" and f.metadata.get("none"):
        return None
    try:
        if kind is tuple:
            value = [int(x.replace("_", "")) for x in text.split(",")]
            if min(value) < 1:
                raise ValueError
            return value
        if kind is bool:
            return {"true": True, "1": True, "false": False, "0": False}[word]
        if kind is int:
            return int(text.replace("_", ""))
        if kind is float:
            value = float(text)
            if not math.isnan(value):  # infinity only where the field's range admits it
                return value
            raise ValueError
        return text
    except (ValueError, KeyError):
        expect = {tuple: "comma-separated positive integers", bool: "true or false",
                  int: "an integer", float: "a finite number"}[kind]
        raise ValueError(f"expected {expect}, got {text!r}") from None


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """argparse's, keeping the epilog's lines and never breaking a name at its hyphen."""

    def _split_lines(self, text, width):
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


#: argparse's classes of an option of one value and of a repeatable one (``action="store"``
#: and ``"append"``), as ``add_argument`` makes them.
STORE, APPEND = (type(argparse.ArgumentParser(add_help=False).add_argument("--x", action=a))
                 for a in ("store", "append"))


class ArgumentParser(argparse.ArgumentParser):
    """argparse, raising ``UsageError`` instead of printing usage and exiting. The options
    named in ``negative_values`` take a value that may start with a minus sign (``--ranges
    -1:0,0:1``), which argparse would otherwise read as an option of its own. An option of
    one value given twice is refused (argparse would keep the last silently), and so is a
    value of an option in ``comma_lists`` that an unquoted space split in two (``--ranges
    -1:0, 0:1``), which argparse would report as a stray positional argument."""

    negative_values = ()
    comma_lists = ()

    def parse_known_args(self, args=None, namespace=None):
        args = join_negative_values(list(sys.argv[1:] if args is None else args),
                                    self.negative_values)
        self._check_words(args)
        return super().parse_known_args(args, namespace)

    def _long_action(self, name):
        """The action of the long option ``name``, or of the one option it abbreviates."""
        actions = self._option_string_actions
        if name in actions:
            return actions[name]
        if not self.allow_abbrev:
            return None
        found = {id(a): a for key, a in actions.items() if key.startswith(name)}
        return next(iter(found.values())) if len(found) == 1 else None

    def _check_words(self, args):
        """``UsageError`` for an option of one value given twice, or a comma list split by a
        space (see the class docstring)."""
        seen, i = set(), 0
        while i < len(args):
            word = args[i]
            if word == "--":
                return
            name, eq, value = word.partition("=")
            action = self._long_action(name) if word.startswith("--") else None
            takes_value = isinstance(action, (STORE, APPEND))
            if not takes_value or action.nargs is not None:
                i += 1
                continue
            if not eq:
                if i + 1 >= len(args):
                    return  # argparse says that it expects a value
                value = args[i + 1]
                i += 1
            i += 1
            flag = next(o for o in action.option_strings if o.startswith("--"))
            nxt = args[i] if i < len(args) else None
            a_value = nxt is not None and (not nxt.startswith("-") or nxt[1:2].isdigit()
                                           or nxt[1:2] == ".")  # "0:1", "-1:0", not "--x"
            if (action.dest in self.comma_lists and a_value
                    and (value.endswith(",") or nxt.startswith(","))):
                raise UsageError(f"{flag} {value!r} is followed by {nxt!r} as a word of its "
                                 "own: quote the value or remove the space")
            if isinstance(action, STORE):
                if action.dest in seen:
                    again = word if eq else f"{word} {value}"
                    again = again if len(again) <= 60 else again[:57] + "..."
                    raise UsageError(f"{flag} is given twice (again as {again!r}); give it "
                                     "once")
                seen.add(action.dest)

    def error(self, message):
        raise UsageError(message)


def join_negative_values(args, options):
    """``["--ranges", "-1:0"]`` -> ``["--ranges=-1:0"]`` for each option in ``options``
    followed by a value that starts with a minus sign and a digit or a dot (a value, not an
    option); everything after ``--`` is left alone."""
    out, i = [], 0
    while i < len(args):
        a = args[i]
        if a == "--":
            out += args[i:]
            break
        nxt = args[i + 1] if i + 1 < len(args) else None
        if (a in options and isinstance(nxt, str) and len(nxt) > 1 and nxt[0] == "-"
                and (nxt[1].isdigit() or nxt[1] == ".")):
            out.append(f"{a}={nxt}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def report(prog, error):
    """Print a ``UsageError`` as the one line every command prints; returns exit code 2."""
    print(f"{prog}: error: {error}", file=sys.stderr)
    return 2


def _integer(text, low, expected, high=None):
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        value = None
    if value is None or value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


#: The largest step count a run may be given: int64 holds it with room (steps add up in
#: int64 arrays), and no run on any machine reaches it.
MAX_COUNT = 2 ** 62


def positive_int(text):
    """argparse type: ``"1_000"`` -> 1000; anything below 1, or above ``MAX_COUNT``, is an
    error."""
    return _integer(text, 1, "a positive integer up to 2**62", MAX_COUNT)


def queue_len(text):
    """argparse type of ``--queue-len``: a positive integer a ``deque`` can hold."""
    return _integer(text, 1, f"a positive integer up to {sys.maxsize}", sys.maxsize)


def seed_int(text):
    """argparse type of ``--seed``: an integer >= 0, which numpy's ``SeedSequence`` and
    Gymnasium's ``reset`` take however large (a negative one they refuse)."""
    return _integer(text, 0, "an integer >= 0")


def nonblank(text):
    """argparse type of a name or path (``--env``, ``--out``, ``--resume``): not blank."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a name, got {text!r}")
    return text


def train_parser():
    """The options of ``python -m dylam_np.train``."""
    p = ArgumentParser(prog="python -m dylam_np.train",
                       description="Train an agent with static or dynamic reward weights.",
                       epilog=preset_lines(), formatter_class=HelpFormatter)
    p.negative_values = ("--ranges", "--weights")
    p.comma_lists = ("ranges", "weights", "names", "set", "param")
    p.add_argument("preset", nargs="?", choices=sorted(PRESETS),
                   help="a ready-made experiment, listed below (may be left out with --env "
                        "or --resume)")
    p.add_argument("--env", type=nonblank,
                   help="any gymnasium id with a vector reward (module:Name-v0 ok)")
    p.add_argument("--names", help="with --env: the reward components' names, comma-separated, "
                   "one per component (default: the environment's reward_names, else r0, r1, "
                   "...); letters, digits, '_', '.' and '-'")
    p.add_argument("--ranges", help="DyLam ranges R_min:R_max per component, comma-separated, "
                   "or 'auto'; " + option_help("ranges"))
    p.add_argument("--weighting", choices=sorted(METHODS), default=None,
                   help="; ".join(f"{k}: {METHODS[k].about}" for k in sorted(METHODS)))
    p.add_argument("--weights", help="static weights w1,...,wN")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a parameter of the weighting method, e.g. temperature=2 for dwa or "
                        "lr=0.05 for lagrangian; repeatable")
    p.add_argument("--total-steps", type=positive_int, help="environment steps to train for")
    p.add_argument("--seed", type=seed_int, help="seed of every random source, an integer >= 0 "
                   "(default 1)")
    p.add_argument("--num-envs", type=positive_int, help="concurrent environments")
    p.add_argument("--tau", type=float, help="DyLam smoothing factor of Eq. 4.5, in [0, 1); "
                   + option_help("tau"))
    p.add_argument("--queue-len", type=queue_len, help="DyLam reward queue length E")
    p.add_argument("--floor", type=float, help="DyLam: a lower bound on every weight, in "
                   "[0, 1/N); " + option_help("floor"))
    p.add_argument("--adv-norm", choices=("weighted", "joint", "none", "component"),
                   help="PPO advantage normalisation; " + option_help("adv_norm"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set one field of the algorithm's config (PPOConfig or DDPGConfig), "
                        "e.g. actor_lr=3e-4 or hidden=128,128; repeatable")
    p.add_argument("--checkpoint-every", type=positive_int, default=None,
                   help="steps between checkpoints (default 100000)")
    p.add_argument("--out", type=nonblank,
                   help="run directory (default runs/<env>__<algo>__<weighting>__<seed>, with "
                        "__ranges-..., __weights-... and each --param off its default before "
                        "the seed)")
    p.add_argument("--resume", type=nonblank, metavar="DIR", help="continue the run saved in DIR "
                   "(with --total-steps, --checkpoint-every and --quiet only)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--dry-run", action="store_true", help="check everything a run checks "
                   "before it writes, print the resolved configuration (where it departs from "
                   "the thesis, with the errata entries) and write nothing")
    return p

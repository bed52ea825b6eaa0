"""The one exception of bad input (each command prints it as one line, exit code 2), that of a
policy gone NaN mid-episode (exit code 1), and the one way a command reports Ctrl-C (one
line, exit code 130)."""
import signal
import sys
from contextlib import contextmanager

#: The shell's status of a process stopped by SIGINT (128 + 2).
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


class NonFinitePolicy(Exception):
    """A policy's output (DDPG's action, PPO's logits) became NaN or infinite mid-episode,
    from finite weights (an observation far outside what it trained on): exit code 1."""


def interrupted(prog):
    """Ctrl-C: the one line every command prints for it; returns exit code 130."""
    print(f"{prog}: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED


@contextmanager
def ctrl_c(prog):
    """Around an entry point's imports and its ``main``: a ``KeyboardInterrupt`` that reaches
    it (Ctrl-C while the libraries load, while an environment is probed, mid-episode) is one
    line and exit code 130 instead of a traceback::

        with ctrl_c(PROG):
            from .runs.evaluate import main
            sys.exit(main())

    So is any other exception once a SIGINT has arrived: numpy turns a Ctrl-C amid the import
    of its C extensions into an ``ImportError`` that no longer holds the interrupt. (A
    command that installs its own SIGINT handler, as ``train`` and ``sweep`` do, keeps it.)"""
    heard = []

    def on_sigint(signum, frame):
        heard.append(signum)
        raise KeyboardInterrupt

    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not an ignored SIGINT
        signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    except KeyboardInterrupt:
        sys.exit(interrupted(prog))
    except Exception:
        if not heard:
            raise
        sys.exit(interrupted(prog))

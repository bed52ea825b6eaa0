"""How a run stops before its end: SIGINT (Ctrl-C) or SIGTERM asks the loop to stop after the
current iteration and write a checkpoint (``Stop``), and a run started by a sweep stops as if
sent SIGTERM once its parent sweep is gone (``watch_parent``). The exit codes are the shell's,
128 + the signal's number."""
import os
import signal
import threading
import time


#: Exit codes of a run stopped by a signal before its end (checkpoint written): the shell's
#: 128 + the signal's number. A run whose parent sweep died stops as if sent SIGTERM.
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


#: Set by the sweep runner to its own PID: a run whose parent is no longer that process
#: (the sweep was killed, ``kill -9`` included) stops as on SIGTERM instead of writing on.
PARENT_ENV = "DYLAM_PARENT_PID"


class Stop:
    """SIGINT (Ctrl-C) or SIGTERM asks the loop to stop after the current iteration and
    write a checkpoint; a second signal aborts at once (the state between two updates is
    sound, so a checkpoint is still written)."""

    def __init__(self):
        self.requested = False
        self.signum, self.why = None, "stopped"

    def __call__(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.request(signum, signal.Signals(signum).name)

    def request(self, signum, why):
        """Stop after this iteration; ``why`` is said in the run's one last line."""
        self.requested, self.signum, self.why = True, signum, why

    @property
    def exit_code(self):
        return EXIT_SIGINT if self.signum in (None, signal.SIGINT) else EXIT_SIGTERM


def watch_parent(stop, parent_pid, poll=0.5):
    """A daemon thread that stops the run once ``parent_pid`` is no longer its parent."""
    def watch():
        while not stop.requested:
            if os.getppid() != parent_pid:
                stop.request(signal.SIGTERM, f"the sweep that started this run (PID "
                             f"{parent_pid}) has gone")
                return
            time.sleep(poll)
    threading.Thread(target=watch, daemon=True, name="watch-parent").start()

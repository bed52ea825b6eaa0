"""One writer per directory: an exclusive lock that dies with its process.

Every command that writes a run directory (``train``, ``train --resume``, each run of a
sweep) or a directory of summaries or figures (``run_summary --out``, ``thesis_figures
--out``) first takes ``DirLock(path)``: an ``fcntl.flock`` on ``path/.lock``, which holds
the PID of the process that took it. A second writer finds the lock held and stops with
one line naming the directory and that PID (``DirLocked``, a ``UsageError``: exit code 2).
The kernel releases the lock when the last process holding the open file ends, however it
ends (``kill -9`` included), so a killed run never leaves a stale lock; the ``.lock`` file
is removed when the lock is released (after ``kill -9`` it stays, harmless: only the lock on
it counts).

The sweep runner takes a run directory's lock before it touches the directory and hands the
open file to the ``train`` process it starts (``inherit_env``): the child then holds the
same lock (``DirLock.inherited``) instead of taking a second one, so no other writer can
slip in between the sweep's checks and the child's first write, and a child that outlives
a killed sweep keeps the directory to itself until it ends.

Why ``fcntl`` and not the ``filelock`` package: the lock must name the PID that holds it
and pass from the sweep to its child as an open file; ``filelock``'s Unix lock is the same
``flock`` call without either, and would be a dependency for twenty lines. The cost is that
this module needs a POSIX system (Linux, macOS), as ``sweep.py``'s ``os.wait4`` already does.
"""
import fcntl
import os

from .errors import UsageError

LOCK = ".lock"
#: Room kept for what a command writes inside its directory (a sweep's ``NAME__SEED/`` and a
#: run's temporary ``checkpoint.npz``), when a path's length is checked.
INSIDE = 128


def check_path_length(path):
    """``UsageError`` unless ``path``, and the files a command writes inside it, fit this
    filesystem: no part longer than a file name may be, the whole within a path's limit
    with ``INSIDE`` bytes to spare. Checked before anything is created, so that a refused
    path leaves nothing behind."""
    path = os.path.abspath(path)
    existing = path
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError):  # not a directory (refused elsewhere), or no limit known
        return
    shown = path if len(path) <= 60 else path[:40] + "..." + path[-17:]
    for part in path.split(os.sep):
        if len(os.fsencode(part)) > name_max:
            raise UsageError(f"{shown!r}: its part {part[:20]}... is {len(os.fsencode(part))} "
                             f"bytes, longer than a file name may be here ({name_max})")
    if len(os.fsencode(path)) + INSIDE > path_max:
        raise UsageError(f"{shown!r} is {len(os.fsencode(path)):,} bytes long: with what is "
                         f"written inside it, longer than a path may be here ({path_max:,}); "
                         "choose a shorter one")


def make_dirs(path):
    """``os.makedirs(path, exist_ok=True)``, all or nothing: if it fails partway (a full disk,
    a permission), the directories it made are removed again and the ``OSError`` raised.
    Returns the directories it made, outermost first."""
    missing, p = [], os.path.abspath(path)
    while not os.path.lexists(p):
        missing.append(p)
        p = os.path.dirname(p)
    made = []
    try:
        for d in reversed(missing):
            try:
                os.mkdir(d)
                made.append(d)
            except FileExistsError:  # another process made it in between: not ours
                if not os.path.isdir(d):
                    raise
    except OSError:
        remove_made(made)
        raise
    return made


def remove_made(made):
    """Remove the directories ``make_dirs`` made (innermost first) while they are empty."""
    for d in reversed(made):
        try:
            os.rmdir(d)
        except FileNotFoundError:  # removed already (a tidy lock's release)
            continue
        except OSError:
            break
SHIPPED = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))), "docs", "data")
#: The environment variable through which a sweep tells ``train`` which open file holds
#: its run directory's lock: ``"FD:PATH"``.
ENV = "DYLAM_RUN_LOCK"


class DirLocked(UsageError):
    """Another process holds the directory's lock."""


class DirLock:
    """An exclusive lock on ``directory`` (created if missing), taken at once or refused.

    Use as a context manager, or ``acquire()`` / ``release()``. ``DirLocked`` if another
    process holds it; ``UsageError`` if the directory cannot be written. ``tidy``: a
    directory that ``acquire`` made and that is still empty is removed on release (a sweep's
    run that never started leaves nothing behind).
    """

    def __init__(self, directory, tidy=False):
        self.dir = os.path.abspath(directory)
        self.made = tidy and not os.path.isdir(self.dir)
        self.path = os.path.join(self.dir, LOCK)
        self.fd = None
        self.owner = False

    def acquire(self):
        check_path_length(self.dir)
        while True:
            made = []
            try:
                made = make_dirs(self.dir)
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                remove_made(made)  # a refused directory leaves nothing behind
                raise UsageError(f"cannot write {self.dir!r}: {e.strerror or e}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                error = _locked(self.dir, fd)
                os.close(fd)
                raise error from None
            if self._is_ours(fd):
                break
            os.close(fd)  # its holder removed the file as we opened it: take the new one
        self.fd, self.owner = fd, True
        try:
            self.stamp()
        except OSError as e:  # a full disk: the lock file cannot hold its PID
            self.release()
            remove_made(made)  # nothing left behind, as for a refused directory
            raise UsageError(f"cannot write {self.dir!r}: {e.strerror or e}") from None
        return self

    def _is_ours(self, fd):
        try:
            return os.path.samestat(os.fstat(fd), os.stat(self.path))
        except FileNotFoundError:
            return False

    def stamp(self):
        """Write this process's PID into the lock file (what a refused writer is told)."""
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)

    def release(self):
        """Remove the lock file (its owner only, not a child holding an inherited lock) and
        unlock: a directory looks afterwards as it did before. A writer that opened the old
        file in between finds it gone once it holds it (``_is_ours``) and tries again."""
        if self.fd is not None:
            if self.owner and self._is_ours(self.fd):
                os.remove(self.path)
            os.close(self.fd)  # closing the last descriptor of the open file unlocks it
            self.fd = None
            if self.made and not os.listdir(self.dir):
                os.rmdir(self.dir)

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()

    def inherit_env(self):
        """``{ENV: ...}`` for a child process started with ``pass_fds=(lock.fd,)``."""
        return {ENV: f"{self.fd}:{self.dir}"}

    @classmethod
    def inherited(cls, directory):
        """The lock on ``directory`` that this process's parent handed it (``ENV``), or None.

        The descriptor is checked to be the lock file of ``directory``, and to hold its lock
        (``flock`` on a descriptor of the open file that holds the lock succeeds at once).
        """
        fd = _handed(directory)
        if fd is None:
            return None
        lock = cls(directory)
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock.path))
            if same:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return None
        if not same:
            return None
        os.environ.pop(ENV)  # not for this process's own children
        os.set_inheritable(fd, False)
        lock.fd = fd
        lock.stamp()
        return lock


def _handed(directory):
    """The descriptor ``ENV`` says this process's parent handed it for ``directory``'s
    lock, or None (no ``ENV``, or one naming another directory)."""
    fd_text, _, path = os.environ.get(ENV, "").partition(":")
    if not fd_text.isdigit() or os.path.abspath(path) != os.path.abspath(directory):
        return None
    return int(fd_text)


def _locked(directory, fd):
    """The ``DirLocked`` for ``directory``, whose lock file ``fd`` another process holds."""
    holder = _read_pid(fd)
    who = f"process {holder}" if holder else "another process"
    return DirLocked(f"{directory!r} is being written by {who}; wait for it to end (one "
                     "writer per directory)")


def _read_pid(fd):
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def refuse_if_locked(directory):
    """``DirLocked`` if a process holds ``directory``'s lock now; creates nothing. (A
    refusal that names the writer says more than one about the files it is writing.) A
    directory whose lock this process was handed (``ENV``) is left to ``lock_dir``."""
    if _handed(directory) is not None:
        return
    try:
        fd = os.open(os.path.join(directory, LOCK), os.O_RDWR)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _locked(os.path.abspath(directory), fd) from None
    finally:
        os.close(fd)


def refuse_shipped(path, what="--out"):
    """``UsageError`` if ``path`` lies in the repository's shipped data, ``docs/data``, which
    only ``run_summary`` writes (into a new group)."""
    shipped = os.path.realpath(SHIPPED)
    target = os.path.realpath(path)
    if target == shipped or target.startswith(shipped + os.sep):
        raise UsageError(f"{what} {path!r} is inside the shipped data {SHIPPED!r}, which only "
                         "python -m dylam_np.run_summary writes; choose another directory")


def lock_dir(directory):
    """The lock this process was handed for ``directory``, else a new one (``DirLocked``
    if another process holds it)."""
    return DirLock.inherited(directory) or DirLock(directory).acquire()

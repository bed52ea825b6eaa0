"""Re-execute the chapter notebooks in place, so that they are committed with their outputs.

Usage, from anywhere (paths are resolved from this file)::

    python notebooks/execute.py                  # every notebooks/*.ipynb, in name order
    python notebooks/execute.py ch2 ch3          # by chapter prefix, stem or file name
    python notebooks/execute.py --check          # list stale or unexecuted notebooks; run nothing

Each notebook runs top to bottom in a fresh kernel of *this* interpreter (``sys.executable``,
through a kernelspec written to a temporary directory, so no ``python3`` kernelspec elsewhere
on the machine is used), with the repository root as working directory and on ``PYTHONPATH``.
If every cell succeeds, the notebook is written back with its outputs, inline figures
included, and with ``metadata["dylam_np"]``: ``code_sha256``, the SHA-256 of its code cells'
sources (``tests/test_notebooks.py`` recomputes it and fails when a code cell changed after the
outputs were made), and ``made_with``, the versions of Python and of the libraries whose
arithmetic the outputs depend on, with the BLAS library, its kernel and its thread count
(``made_with``), so a reader can rebuild the environment (``constraints.txt``) and see which
CPU the numbers came from. If a cell fails, the kernel dies or the file cannot be written
(it is written to a temporary file beside it and renamed into place), the file is left
untouched, one line says so, and the command exits with status 1 after the other notebooks
have run. Ctrl-C kills the running kernel, leaves its notebook untouched, and is one line,
exit status 130; so is a Ctrl-C at any other time (while the libraries import, in
``--check``). A notebook that could not be written back is refused before any runs.

What is written must not depend on the machine beyond float noise: cell timings are not
recorded, consecutive prints of a cell are merged into one output (the kernel splits them by
timing), the kernelspec is the plain ``python3`` one, and a notebook whose outputs mention
this machine's paths (the repository root, the home or temporary directory, the Python
prefix) is refused (``machine_paths``). Seeding is the notebooks' own job.

Bad input (an unknown option or name, a timeout that is not a positive number of seconds, a
notebook file that is not JSON or not a valid nbformat 4 notebook) is one line on stderr,
``python notebooks/execute.py: error: ...``, with exit code 2; every named notebook is read
and checked before any is run, so nothing is written.

This script is the one place that knows how a notebook is executed; the test suite imports
``run``, ``code_sha256`` and ``machine_paths`` from it. It is not part of the ``dylam_np``
package, which stays free of Jupyter.
"""
import signal
import sys

try:  # a Ctrl-C this early is one line too (``_entry``'s, once it is defined)
    import argparse
    import hashlib
    import json
    import math
    import os
    import subprocess
    import tempfile
    import time
    import warnings
    from pathlib import Path
except KeyboardInterrupt:
    if __name__ != "__main__":
        raise
    print("python notebooks/execute.py: interrupted: nothing written", file=sys.stderr)
    sys.exit(130)

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
KERNEL_NAME = "dylam-np-python"
#: The kernelspec recorded in every notebook: the ordinary one a reader's Jupyter has.
KERNELSPEC = {"display_name": "Python 3", "language": "python", "name": "python3"}
METADATA_KEY = "dylam_np"
#: The libraries whose versions a notebook's metadata records.
PACKAGES = ("numpy", "gymnasium", "pymunk", "matplotlib", "threadpoolctl")
PROG = "python notebooks/execute.py"


class UsageError(SystemExit):
    """Bad input: ``main`` prints it as one line with exit code 2. A ``SystemExit``, so a
    caller of ``resolve`` outside ``main`` still stops with the message."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse, raising ``UsageError`` instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def code_sha256(nb):
    """SHA-256 of the sources of ``nb``'s code cells, in order (markdown does not count)."""
    sources = [cell.source for cell in nb.cells if cell.cell_type == "code"]
    return hashlib.sha256(json.dumps(sources, ensure_ascii=False).encode("utf-8")).hexdigest()


def recorded_sha256(nb):
    """The hash ``execute.py`` recorded when it last wrote ``nb``'s outputs, or None."""
    return nb.metadata.get(METADATA_KEY, {}).get("code_sha256")


def made_with():
    """``{"python": ..., "numpy": ..., ..., "blas": {...}}``: what a kernel of this interpreter
    computes with, asked of a fresh interpreter with this environment (the kernel's): Python's
    and ``PACKAGES``' versions and ``dylam_np.core.blas.blas_config()`` (library, version, kernel,
    threads)."""
    code = ("import json, platform, importlib.metadata as m, numpy\n"
            "from dylam_np.core.blas import blas_config\n"
            f"print(json.dumps(dict(python=platform.python_version(), "
            f"**{{p: m.version(p) for p in {PACKAGES!r}}}, blas=blas_config())))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout)


def write_kernel_spec(directory):
    """A kernelspec in ``directory`` whose argv runs ipykernel under ``sys.executable``.

    Returns a ``KernelSpecManager`` that sees only that kernelspec.
    """
    from jupyter_client.kernelspec import KernelSpecManager

    spec_dir = Path(directory) / KERNEL_NAME
    spec_dir.mkdir(parents=True, exist_ok=True)
    pythonpath = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    spec = {
        "argv": [sys.executable, "-Xfrozen_modules=off", "-m", "ipykernel_launcher",
                 "-f", "{connection_file}"],
        "display_name": f"dylam-np ({sys.executable})",
        "language": "python",
        # inline figures whatever MPLBACKEND the caller has (CI sets Agg, which shows none)
        "env": {"PYTHONPATH": pythonpath, "PYDEVD_DISABLE_FILE_VALIDATION": "1",
                "MPLBACKEND": "module://matplotlib_inline.backend_inline"},
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    return KernelSpecManager(kernel_dirs=[str(directory)], ensure_native_kernel=False)


#: The kernel managers of the notebooks running now (one at a time), and whether Ctrl-C
#: stopped one: see ``_interrupt``.
_RUNNING, _INTERRUPTED = [], []


def _interrupt():
    """Ctrl-C while a notebook runs: kill its kernel at once (shut down politely, it would
    log a traceback for each reply it can no longer send) and remember why it died, so that
    ``run`` raises KeyboardInterrupt rather than nbclient's dead-kernel error."""
    _INTERRUPTED.append(True)
    for km in list(_RUNNING):
        process = getattr(getattr(km, "provisioner", None), "process", None)
        if process is not None and process.poll() is None:
            process.kill()


def _take_ctrl_c():
    """Ctrl-C goes to ``_interrupt`` from here on (nbclient's own handler, installed just
    before, would shut the kernel down politely while it starts or a cell waits on it)."""
    import asyncio
    import signal
    try:
        asyncio.get_event_loop().add_signal_handler(signal.SIGINT, _interrupt)
    except (RuntimeError, NotImplementedError):  # not the main thread, or Windows
        pass


def _client_class():
    """``nbclient.NotebookClient`` with Ctrl-C taken over as the kernel starts."""
    import nbclient

    class Client(nbclient.NotebookClient):
        async def async_start_new_kernel(self, **kwargs):
            _take_ctrl_c()
            await super().async_start_new_kernel(**kwargs)
            if _INTERRUPTED:  # pressed before the kernel process existed
                _interrupt()
                raise KeyboardInterrupt

    return Client


def run(nb, kernel_spec_manager, timeout_s=600):
    """Execute ``nb`` in place in a fresh kernel, cwd = the repository root.

    ``timeout_s`` bounds the whole notebook (each cell may use what the earlier ones left).
    Raises ``nbclient.exceptions.CellExecutionError`` on the first failing cell and
    ``CellTimeoutError`` past the deadline. Returns the elapsed seconds (for the caller to
    print; it is never written into the notebook).
    """
    import nbclient
    from jupyter_client.manager import AsyncKernelManager

    start = time.perf_counter()

    def remaining(cell):
        # nbclient treats a timeout <= 0 as "no timeout"; keep at least one second
        return max(1.0, timeout_s - (time.perf_counter() - start))

    km = AsyncKernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=kernel_spec_manager)
    client = _client_class()(
        nb, km=km, timeout_func=remaining, startup_timeout=120, allow_errors=False,
        record_timing=False, resources={"metadata": {"path": str(ROOT)}})
    _RUNNING.append(km)
    try:
        client.execute(cwd=str(ROOT))
    except BaseException as e:
        # a kernel killed by _interrupt surfaces as nbclient's dead-kernel error; either
        # way, nbclient's exit-time cleanup must not go looking for the killed kernel
        if _INTERRUPTED or isinstance(e, KeyboardInterrupt):
            import atexit
            atexit.unregister(client._cleanup_kernel)
            raise KeyboardInterrupt from None
        raise
    finally:
        _RUNNING.remove(km)
    if _INTERRUPTED:
        raise KeyboardInterrupt
    coalesce_streams(nb)
    nb.metadata["kernelspec"] = dict(KERNELSPEC)
    return time.perf_counter() - start


def coalesce_streams(nb):
    """Merge consecutive stream outputs of one cell (stdout with stdout, stderr with stderr).

    The kernel splits a cell's prints into messages by timing, so the same run can come back
    as one output or as two; merged, the written file is the same from run to run.
    """
    for cell in nb.cells:
        merged = []
        for out in cell.get("outputs", []):
            if (merged and out.get("output_type") == "stream"
                    and merged[-1].get("output_type") == "stream"
                    and merged[-1].get("name") == out.get("name")):
                merged[-1]["text"] += out["text"]
            else:
                merged.append(out)
        if "outputs" in cell:
            cell["outputs"] = merged


def _output_texts(nb):
    """Every text an output of ``nb`` carries (streams, text/* data, tracebacks)."""
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if "text" in out:
                yield out["text"]
            for mime, value in out.get("data", {}).items():
                if mime.startswith("text/") or mime.endswith("json"):
                    yield value if isinstance(value, str) else json.dumps(value)
            yield "\n".join(out.get("traceback", []))


def machine_paths(nb):
    """The absolute paths of this machine that ``nb``'s outputs mention (should be none)."""
    candidates = {str(ROOT), os.path.realpath(ROOT), tempfile.gettempdir(),
                  os.path.realpath(tempfile.gettempdir()), str(Path.home()), sys.prefix,
                  sys.base_prefix}
    candidates = {c for c in candidates if len(c) > 1}  # never "/"
    found = set()
    for text in _output_texts(nb):
        found.update(c for c in candidates if c in text)
    return sorted(found)


def resolve(names):
    """Notebook paths for command-line names: "ch2", "ch2_background", "ch2_background.ipynb"
    or a path; no names means every notebook."""
    notebooks = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
    if not names:
        return notebooks
    chosen = []
    for name in names:
        path = Path(name)
        if path.suffix == ".ipynb" and path.is_file():
            matches = [path.resolve()]
        elif path.suffix == ".ipynb" and len(path.parts) > 1:
            raise UsageError(f"{name!r}: no such notebook file")
        else:
            stem = path.name.removesuffix(".ipynb")
            matches = [p for p in notebooks if p.stem == stem or p.stem.startswith(stem + "_")]
        if len(matches) != 1:
            known = ", ".join(p.stem for p in notebooks)
            raise UsageError(f"{name!r} names {len(matches)} notebooks; known: {known}")
        if matches[0] not in chosen:
            chosen.append(matches[0])
    return chosen


def read_notebook(path):
    """The nbformat 4 notebook at ``path``; ``UsageError`` naming the file and what is wrong
    (not readable, not JSON, not a notebook nbformat can validate)."""
    import nbformat

    where = _relative(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"{where}: cannot be read ({getattr(e, 'strerror', None) or e})")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise UsageError(f"{where}: is not JSON ({e.msg} at line {e.lineno} column {e.colno}); "
                         "restore it with git checkout")
    if not isinstance(data, dict) or data.get("nbformat") != 4:
        what = (f"nbformat {data.get('nbformat', '(none)')}" if isinstance(data, dict)
                else f"a JSON {type(data).__name__}")
        raise UsageError(f"{where}: is {what}, expected an nbformat 4 notebook")
    try:
        with warnings.catch_warnings():  # nbformat warns on what it would repair
            warnings.simplefilter("ignore")
            nbformat.validate(nbformat.from_dict(json.loads(text)))
    except Exception as e:  # jsonschema's ValidationError, or whatever a broken cell raises
        message = getattr(e, "message", None) or str(e)
        raise UsageError(f"{where}: is not a valid notebook "
                         f"({' '.join(str(message).split())[:120]})")
    return nbformat.reads(text, as_version=4)


def _relative(path):
    try:
        return path.relative_to(ROOT)
    except ValueError:
        return path


def check_writable(path):
    """``UsageError`` unless ``path`` can be written back in place (the file, and its
    directory for the temporary file ``write_notebook`` renames over it)."""
    where = Path(path).parent
    if not os.access(path, os.W_OK) or not os.access(where, os.W_OK | os.X_OK):
        raise UsageError(f"{_relative(path)}: cannot be written back (permission denied on "
                         f"{'the file' if not os.access(path, os.W_OK) else where}); "
                         "nothing run")


def write_notebook(nb, path):
    """Write ``nb`` over ``path`` atomically: a temporary file beside it, renamed into place,
    so a write that fails (a full disk, a directory made read-only meanwhile) leaves the
    notebook as it was. Its permission bits are kept."""
    import nbformat

    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        text = nbformat.writes(nb)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text if text.endswith("\n") else text + "\n")  # as nbformat.write
        os.chmod(tmp, path.stat().st_mode & 0o7777)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def status(nb):
    """"ok", "stale" (code changed since the outputs) or "unexecuted" (no recorded run)."""
    recorded = recorded_sha256(nb)
    if recorded is None:
        return "unexecuted"
    return "ok" if recorded == code_sha256(nb) else "stale"


def main(argv=None):
    parser = ArgumentParser(
        prog=PROG,
        description="Re-execute notebooks in place with their outputs (see the module docstring).")
    parser.add_argument("names", nargs="*", help="notebooks to run (default: all)")
    parser.add_argument("--check", action="store_true",
                        help="only report which notebooks are stale or unexecuted")
    parser.add_argument("--timeout", type=float, default=600,
                        help="seconds allowed per notebook (default 600)")
    try:
        args = parser.parse_args(argv)
        if not (math.isfinite(args.timeout) and args.timeout > 0):
            raise UsageError(f"--timeout must be a positive number of seconds, got "
                             f"{args.timeout}")
        notebooks = [(path, read_notebook(path)) for path in resolve(args.names)]
        for path, _ in notebooks:  # written back in place once it has run: refused before
            check_writable(path)
    except UsageError as e:  # before any notebook runs: nothing is written
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2

    import nbformat

    if args.check:
        bad = 0
        for path, nb in notebooks:
            state = status(nb)
            bad += state != "ok"
            print(f"{state:>10}  {_relative(path)}")
        return 1 if bad else 0

    failed, current = [], [None]
    try:
        import nbclient
        _run_all(notebooks, args, failed, current, nbclient)
    except KeyboardInterrupt:  # Ctrl-C: the notebook being run is not written; one line
        where = f"{_relative(current[0])} left unchanged" if current[0] else "nothing written"
        print(f"{PROG}: interrupted: {where}", file=sys.stderr)
        return 130
    if failed:
        print("failed: " + ", ".join(str(_relative(p)) for p in failed))
        return 1
    return 0


def _run_all(notebooks, args, failed, current, nbclient):
    """Run and write back each notebook; ``failed`` collects those that were not written,
    ``current[0]`` is the one running (for the line an interrupt prints)."""
    environment = made_with()
    with tempfile.TemporaryDirectory() as kernels:
        ksm = write_kernel_spec(kernels)
        for path, nb in notebooks:
            current[0] = path
            print(f"{_relative(path)}: running ...", flush=True)
            try:
                elapsed = run(nb, ksm, args.timeout)
            except nbclient.exceptions.DeadKernelError:
                print(f"{PROG}: error: {_relative(path)}: the kernel died (a cell ended its "
                      "process, or it ran out of memory); file left unchanged", file=sys.stderr)
                failed.append(path)
                continue
            except (nbclient.exceptions.CellExecutionError,
                    nbclient.exceptions.CellTimeoutError) as err:
                print(f"{_relative(path)}: the failing cell and its output:\n{err}", flush=True)
                what = (f"{err.ename}: {err.evalue}" if hasattr(err, "ename")
                        else str(err).strip().splitlines()[-1])
                print(f"{PROG}: error: {_relative(path)}: a cell raised {what} (above); file "
                      "left unchanged", file=sys.stderr)
                failed.append(path)
                continue
            leaked = machine_paths(nb)
            if leaked:
                print(f"{_relative(path)}: FAILED, outputs mention this machine's paths "
                      f"{leaked}; file left unchanged", file=sys.stderr)
                failed.append(path)
                continue
            nb.metadata[METADATA_KEY] = {"code_sha256": code_sha256(nb),
                                         "made_with": environment}
            try:
                write_notebook(nb, path)
            except OSError as e:
                print(f"{PROG}: error: {_relative(path)}: ran, but cannot be written "
                      f"({e.strerror or e}); file left unchanged", file=sys.stderr)
                failed.append(path)
                continue
            current[0] = None
            size_kb = path.stat().st_size / 1024
            print(f"{_relative(path)}: executed in {elapsed:.1f} s, written ({size_kb:.0f} kB)",
                  flush=True)


def _entry():
    """The command: ``main``, with a Ctrl-C at any time one line and exit status 130 (in
    ``--check``, and while nbformat, nbclient and their dependencies import, which ``main``'s
    own handler does not cover). A Ctrl-C amid an import can surface as another exception
    (an ``ImportError`` of a half-loaded module); once a SIGINT has arrived, it counts as
    the interrupt."""
    heard = []

    def on_sigint(signum, frame):
        heard.append(signum)
        raise KeyboardInterrupt

    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not ignored
        signal.signal(signal.SIGINT, on_sigint)
    try:
        return main()
    except KeyboardInterrupt:
        pass
    except Exception:
        if not heard:
            raise
    print(f"{PROG}: interrupted: nothing written", file=sys.stderr)
    return 130


if __name__ == "__main__":
    sys.exit(_entry())

"""One BLAS thread for every training and evaluation loop, however the process started.

A run's floats depend on how many threads the BLAS library splits a matrix product into:
the partial sums are added in another order, the last bit of a weight moves, and a chaotic
run turns that bit into another learning curve. So the loops run with ``BLAS_THREADS``
threads, set at run time with threadpoolctl (``threadpool_limits`` of scikit-learn's
maintainers), not through ``OPENBLAS_NUM_THREADS``, which only counts if it is set before
numpy is first imported: a notebook or a script that imported numpy first would otherwise
train with every core, and the command line with one.

``one_blas_thread`` wraps a function or method: its body runs under the limit, which is
lifted when the last wrapped call running (in any thread) returns, so the caller's own numpy
keeps its threads. A nested call only counts itself in. Another machine's BLAS kernels (``OPENBLAS_CORETYPE``)
can still move the last bit; docs/reproducibility.md says what is exact where.
"""
import functools
import threading

#: BLAS threads inside the loops. The networks are small (64 x 64): on the 2-core reference
#: machine one thread was about 20% faster than two for the PPO loop, and it leaves the
#: other core to the environments or to a second run of a sweep.
BLAS_THREADS = 1

_lock = threading.Lock()
_active = 0      # wrapped calls running now, in every thread
_limiter = None  # threadpoolctl's limiter while one is
_controller = None


def controller():
    """threadpoolctl's view of the BLAS libraries this process has loaded (made once)."""
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController
        _controller = ThreadpoolController()
    return _controller


def blas_config():
    """``{"blas": ..., "version": ..., "kernel": ..., "threads": ...}`` of the first BLAS
    library loaded (what a notebook's metadata records), or {} where threadpoolctl sees none."""
    for lib in controller().info():
        if lib.get("user_api") == "blas":
            return {"blas": lib.get("internal_api"), "version": lib.get("version"),
                    "kernel": lib.get("architecture"), "threads": lib.get("num_threads")}
    return {}


def one_blas_thread(fn):
    """Decorator: run ``fn`` with ``BLAS_THREADS`` BLAS threads (restored afterwards)."""
    @functools.wraps(fn)
    def limited(*args, **kwargs):
        global _active, _limiter
        with _lock:
            if _active == 0:
                _limiter = controller().limit(limits=BLAS_THREADS, user_api="blas")
            _active += 1
        try:
            return fn(*args, **kwargs)
        finally:
            with _lock:
                _active -= 1
                if _active == 0:
                    _limiter.restore_original_limits()
                    _limiter = None
    return limited

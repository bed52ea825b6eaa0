"""``python -m dylam_np.compare``: the command line of ``dylam_np/experiments/compare.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.compare"):
        from .experiments.compare import main
        sys.exit(main())
else:
    from .experiments.compare import main  # noqa: F401

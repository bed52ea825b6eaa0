"""``python -m dylam_np.sweep``: the command line of ``dylam_np/experiments/sweep.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.sweep"):
        from .experiments.sweep import main
        sys.exit(main())
else:
    from .experiments.sweep import main  # noqa: F401

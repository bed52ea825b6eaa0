"""``python -m dylam_np.run_summary``: the command line of ``dylam_np/experiments/summaries.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.run_summary"):
        from .experiments.summaries import main
        sys.exit(main())
else:
    from .experiments.summaries import main  # noqa: F401

"""``python -m dylam_np.sweep``: the command line of ``dylam_np/experiments/sweep.py``."""
import sys

from .experiments.sweep import main

if __name__ == "__main__":
    sys.exit(main())

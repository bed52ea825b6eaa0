"""``python -m dylam_np.compare``: the command line of ``dylam_np/experiments/compare.py``."""
import sys

from .experiments.compare import main

if __name__ == "__main__":
    sys.exit(main())

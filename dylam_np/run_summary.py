"""``python -m dylam_np.run_summary``: the command line of ``dylam_np/experiments/summaries.py``."""
import sys

from .experiments.summaries import main

if __name__ == "__main__":
    sys.exit(main())

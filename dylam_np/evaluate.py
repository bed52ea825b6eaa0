"""``python -m dylam_np.evaluate``: the command line of ``dylam_np/runs/evaluate.py``."""
import sys

from .runs.evaluate import main

if __name__ == "__main__":
    sys.exit(main())

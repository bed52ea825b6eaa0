"""``python -m dylam_np.train``: the command line of ``dylam_np/runs/train.py``."""
import sys

from .runs.train import main

if __name__ == "__main__":
    sys.exit(main())

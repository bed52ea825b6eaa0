"""``python -m dylam_np.check_env``: the command line of ``dylam_np/runs/check_env.py``."""
import sys

from .runs.check_env import main

if __name__ == "__main__":
    sys.exit(main())

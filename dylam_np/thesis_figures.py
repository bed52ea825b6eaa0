"""``python -m dylam_np.thesis_figures``: the command line of ``dylam_np/figures/thesis.py``."""
import sys

from .figures.thesis import main

if __name__ == "__main__":
    sys.exit(main())

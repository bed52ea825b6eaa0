"""``python -m dylam_np.explorer``: the command line of ``dylam_np/figures/explorer.py``."""
import sys

from .figures.explorer import main

if __name__ == "__main__":
    sys.exit(main())

"""``python -m dylam_np.diagram``: the command line of ``dylam_np/figures/diagram.py``."""
import sys

from .figures.diagram import main

if __name__ == "__main__":
    sys.exit(main())

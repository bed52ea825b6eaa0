"""``python -m dylam_np.diagram``: the command line of ``dylam_np/figures/diagram.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.diagram"):
        from .figures.diagram import main
        sys.exit(main())
else:
    from .figures.diagram import main  # noqa: F401

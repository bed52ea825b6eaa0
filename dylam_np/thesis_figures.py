"""``python -m dylam_np.thesis_figures``: the command line of ``dylam_np/figures/thesis.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.thesis_figures"):
        from .figures.thesis import main
        sys.exit(main())
else:
    from .figures.thesis import main  # noqa: F401

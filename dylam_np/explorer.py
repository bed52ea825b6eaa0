"""``python -m dylam_np.explorer``: the command line of ``dylam_np/figures/explorer.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.explorer"):
        from .figures.explorer import main
        sys.exit(main())
else:
    from .figures.explorer import main  # noqa: F401

"""``python -m dylam_np.train``: the command line of ``dylam_np/runs/train.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.train"):
        from .runs.train import main
        sys.exit(main())
else:
    from .runs.train import main  # noqa: F401

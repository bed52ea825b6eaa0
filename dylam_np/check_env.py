"""``python -m dylam_np.check_env``: the command line of ``dylam_np/runs/check_env.py``."""
import sys

from .runs.errors import ctrl_c

if __name__ == "__main__":  # Ctrl-C, while the libraries load too: one line, exit 130
    with ctrl_c("python -m dylam_np.check_env"):
        from .runs.check_env import main
        sys.exit(main())
else:
    from .runs.check_env import main  # noqa: F401

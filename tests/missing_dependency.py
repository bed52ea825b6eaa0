"""An environment module that needs a package that is not installed (as MO-Gymnasium's
minecart needs scipy): ``tests/broken_envs.py`` registers ``NeedsPackage-v0`` with its entry
point here, so making it raises ModuleNotFoundError for ``no_such_simulator_pkg``."""
import no_such_simulator_pkg  # noqa: F401

from tests.toy_envs import ToyWalk as Env  # noqa: F401

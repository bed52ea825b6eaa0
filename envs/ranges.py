"""The DyLam ranges ``[R_min, R_max]`` of each environment's reward components, in a module
that imports nothing but NumPy: what ``dylam_np/experiments/arms.py`` shifts for its range-sensitivity
sweeps without loading Box2D or pymunk. Each environment's ``reward_ranges`` is a copy.
"""
import numpy as np

#: LunarLanderStrat (Section 5.1.2), in the order of its REWARD_NAMES.
LUNAR_LANDER_STRAT = np.array([
    [-1.0, 0.0],     # X
    [-1.0, 0.0],     # Y
    [-0.8, -0.03],   # Speed_X
    [-0.5, -0.02],   # Speed_Y
    [-1.0, 0.0],     # Angle
    [-1.0, -0.2],    # Power_X
    [-1.0, -0.2],    # Power_Y
    [-1.0, 1.0],     # Leg_left
    [-1.0, 1.0],     # Leg_right
    [-1.0, 1.0],     # Land
])

#: VSSStrat (Move, Ball, Energy, Goal): the thesis's ranges, on episode returns.
VSS_STRAT = np.array([[0.0, 0.5], [0.0, 1.0], [-2.0, -1.0], [0.0, 1.0]])

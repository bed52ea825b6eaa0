"""The grid world of Fig. 5 as a Gymnasium env, ``dylam/GridWorld-v0``, with an X/Y vector reward.

Chapter 4 illustrates DyLam on a grid world whose reward is split into two potential-based
components, one for the X and one for the Y distance to the goal (Fig. 5; the figure itself is
missing from the text, see ``dylam_np.theory.examples.GRID_WORLD_FIG5`` for our reconstruction). The
layout, the state numbering, the actions and the potentials are imported from
``dylam_np.theory``, which builds the exact tabular MDP of the same world
(``theory.examples.grid_world_fig5``); ``tests/test_grid_world.py`` checks that the two agree
transition by transition.

====================  =====================================================================
observation           ``Discrete(S)``: the state index s of ``theory.examples.grid_cells`` (free
                      cells in reading order)
action                ``Discrete(4)``: up, right, down, left (``theory.examples.GRID_ACTIONS``); a move
                      into a wall or off the grid stays put; with probability ``slip`` the
                      action is replaced by a uniformly random one
reward                float64 vector (r_X, r_Y), r_i = phi_i(s') - phi_i(s) with
                      phi_X = -|x - x_goal| / max|x - x_goal| (likewise Y), both in [-1, 0]
terminated            on reaching the goal "G"
truncated             by the registered ``TimeLimit`` (100 steps)
reward_ranges         [[0, 1], [0, 1]]: the undiscounted return telescopes to
                      phi(s_T) - phi(s_0); the start has phi = (-1, -1) and phi <= 0, so each
                      component's return is in [0, 1], 1 exactly when the goal is reached
====================  =====================================================================
"""
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dylam_np.theory import (GRID_ACTIONS, GRID_WORLD_FIG5, grid_cells, grid_potentials,
                             grid_return_ranges)


class GridWorld(gym.Env):
    """Fig. 5's grid world with the vector reward (r_X, r_Y) of two potential differences."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}
    reward_names = ("X", "Y")
    reward_dim = 2

    def __init__(self, render_mode=None, slip=0.0, layout=GRID_WORLD_FIG5):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        if not 0 <= slip <= 1:
            raise ValueError(f"slip must be in [0, 1], got slip={slip!r}")
        self.render_mode, self.slip, self.layout = render_mode, float(slip), tuple(layout)
        self.cells, self.start, self.goal = grid_cells(self.layout)
        self._index = {xy: s for s, xy in enumerate(self.cells)}
        self.phi = grid_potentials(self.layout)  # (S, 2): phi_X, phi_Y of each state
        self.observation_space = spaces.Discrete(len(self.cells))
        self.action_space = spaces.Discrete(len(GRID_ACTIONS))
        # One step moves x or y by at most one cell, so |r_i| <= the potential change of one cell.
        high = np.max([np.abs(self.phi[self._move(s, a)] - self.phi[s])
                       for s in range(len(self.cells)) for a in range(len(GRID_ACTIONS))], axis=0)
        self.reward_space = spaces.Box(-high, high, shape=(2,), dtype=np.float64)
        self.reward_ranges = grid_return_ranges(self.layout)  # (2, 2): [R_min, R_max] per component
        self.s = self.start

    def _move(self, s, a):
        """Next state of the deterministic move a from state s (walls and the border stop it)."""
        x, y = self.cells[s]
        dx, dy = GRID_ACTIONS[a][1]
        return self._index.get((x + dx, y + dy), s)

    def reset(self, *, seed=None, options=None):
        """Start at "S"; ``options={"state": s}`` starts in state s instead (for tests)."""
        super().reset(seed=seed)
        self.s = self.start
        if options and "state" in options:
            s = options["state"]
            if not self.observation_space.contains(s):
                raise ValueError(f"options['state'] must be a state index in "
                                 f"[0, {len(self.cells)}), got {s!r}")
            self.s = int(s)
        return self.s, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in {{0, 1, 2, 3}}, got {action!r}")
        if self.slip > 0 and self.np_random.random() < self.slip:
            action = self.np_random.integers(len(GRID_ACTIONS))
        # The goal is terminal: absorbing with zero reward, as in theory.grid_world_fig5.
        s_next = self.goal if self.s == self.goal else self._move(self.s, int(action))
        reward = self.phi[s_next] - self.phi[self.s]  # (r_X, r_Y): potential differences
        self.s = s_next
        return s_next, reward, s_next == self.goal, False, {}

    def render(self):
        if self.render_mode != "ansi":
            return None
        rows = [list(line) for line in self.layout]
        x, y = self.cells[self.s]
        rows[len(rows) - 1 - y][x] = "A"
        return "\n".join("".join(r) for r in rows) + "\n"

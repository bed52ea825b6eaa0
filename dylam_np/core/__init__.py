"""The algorithms, in plain NumPy: the networks and their hand-written backward passes
(``nn.py``), Adam and gradient clipping (``optim.py``), the categorical policy
(``distributions.py``), GAE and the rollout and replay storage (``buffers.py``),
Ornstein-Uhlenbeck noise (``noise.py``), what PPO and DDPG share (``agent.py``), PPO with
reward weighting (``ppo.py``, Algorithms 2 and 4) and DDPG (``ddpg.py``, Algorithms 1 and 3),
their hyperparameters (``hyperparams.py``, Tables 2 and 3) and how each field declares its
valid values (``fields.py``); the checks of a saved state (``state_dicts.py``), finite
differences (``gradcheck.py``) and the one BLAS thread of the loops (``blas.py``). Nothing here
knows about command lines, files or experiments."""

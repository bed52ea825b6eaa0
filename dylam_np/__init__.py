"""dylam-np: DyLam, the dynamic reward-weighting method, in plain NumPy.

Modules follow the thesis: ``nn`` (layers, MLP, backprop), ``optim`` (Adam, clipping),
``distributions`` (categorical), ``weighting`` (static and dynamic lambda, Eqs. 4.5-4.7),
``buffers`` (GAE, rollout and replay storage), ``ppo`` (Algorithms 2 and 4), ``ddpg``
(Algorithms 1 and 3), ``noise`` (Ornstein-Uhlenbeck), ``theory`` (tabular MDPs and the
theorem checks), ``stats`` (rliable's IQM, stratified bootstrap CIs, probability of
improvement), ``train`` / ``evaluate`` / ``sweep`` / ``plot`` (command lines), ``exercises``
(the checkers of the notebooks' build-it-yourself exercises; solutions in
``exercise_solutions``).
"""
__version__ = "0.1.0"

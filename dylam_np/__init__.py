"""dylam-np: DyLam, the dynamic reward-weighting method, in plain NumPy.

One folder per layer; a module imports its own layer and the ones below, never one above
(``tests/test_layout.py`` reads the imports and fails on an upward one or a cycle):

=================  ===========================================================================
``core/``          the algorithms: networks and backprop (``nn``), ``optim``, ``distributions``,
                   ``buffers`` (GAE, rollouts, replay), ``noise``, ``ppo`` (Algorithms 2, 4),
                   ``ddpg`` (Algorithms 1, 3), their ``hyperparams`` (Tables 2, 3) and ``fields``
``theory/``        exact tabular MDPs, the policy-gradient theorems and their checks
``weighting/``     static and dynamic lambda: ``dylam`` (Eqs. 4.5-4.7), its rivals, one file each
``runs/``          one run: its options and configuration, the presets, the run directory, the
                   training and evaluation loops
``experiments/``   many runs: sweeps as data, their backends, summaries, statistics, comparisons
``figures/``       what is drawn from runs and shipped data
``course/``        the notebooks' helpers, exercises, solutions and worked answers, by chapter
=================  ===========================================================================

The modules at the top are the command lines, thin entry points into those layers:
``python -m dylam_np.train``, ``evaluate``, ``sweep``, ``compare``, ``run_summary``,
``thesis_figures``, ``explorer``, ``diagram`` and ``check_env``.
"""
__version__ = "0.1.0"

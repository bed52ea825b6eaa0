"""Many runs: the experiments as data (``arms.py``: Table 1, the searches and what they chose;
``sweeps.py``: which arms a sweep runs, on which seeds), the command line that runs a sweep
(``sweep.py``) on local processes or Ray (``backend_local.py``, ``backend_ray.py``), what is
measured of a run (``measures.py``), the summaries shipped in ``docs/data`` (``summaries.py``),
rliable's statistics (``stats.py``), the comparison table (``compare.py``), and DyLam replayed
on a logged run (``replay.py``)."""

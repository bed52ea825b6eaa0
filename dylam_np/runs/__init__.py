"""One run: the command line's options (``options.py``) and the configuration they resolve to
(``run_config.py``, saved as ``config.json``), the presets and where each departs from the
thesis (``presets.py``), what a run learns of its environment first (``env_probe.py``) and the
reward contract it holds the environment to (``env_contract.py``; ``check_env.py`` checks an
environment and suggests its ranges), the run
directory's format, reader and writer (``run_format.py``, ``run_dir.py``, ``run_writer.py``)
and its lock (``locking.py``), the training and evaluation loops (``train.py``,
``evaluate.py``, with ``stopping.py`` for signals), ``--dry-run`` (``dry_run.py``), the memory
check (``memory.py``), and the curves and figures a run draws of itself (``smoothing.py``,
``run_plots.py``)."""

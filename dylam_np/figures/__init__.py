"""What is drawn: learning curves of groups of runs (``curves.py``), DyLam's weights beside the
returns that move them (``dylam_run.py``), the thesis's figures (``thesis.py``, ``python -m
dylam_np.thesis_figures``), the data-flow diagram (``diagram.py``), the grid world
(``grid_world.py``), the explorer of a run's ranges and smoothing (``explorer.py``), and how a
notebook shows a figure or a table (``notebook.py``, ``tables.py``)."""

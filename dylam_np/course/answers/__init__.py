"""The worked answers to the notebooks' open exercises, one module per chapter (``ch2.py``,
...). Each function computes what an answer quotes, prints it and asserts the claims the
answer makes, so a notebook shows a one-line call after the folded answer and the numbers
in the prose come from running code; the notebooks run that call inside
``dylam_np.figures.notebook.folded``, so its numbers are folded too. Read a module once you have tried the exercise: it
gives the answer away."""

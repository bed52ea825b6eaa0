"""One written-out solution per exercise, a module per chapter (``ch1.py`` ... ``ch7.py``), as
a student would write it: plain NumPy, a few lines each, without the library's speed-ups, so that
a notebook can show one in a folded block (``source("check_gae")``). Each passes its checker
(``tests/test_exercises.py``); ``SOLUTIONS`` maps a checker's name to its solution."""
import inspect

from . import capstone, ch1, ch2, ch3, ch4, ch5, ch6, ch7

SOLUTIONS = {name: solution for chapter in (ch1, ch2, ch3, ch4, ch5, ch6, ch7, capstone)
             for name, solution in chapter.SOLUTIONS.items()}


def source(check):
    """The source text of the solution to ``check`` (a checker's name), for a notebook."""
    return inspect.getsource(SOLUTIONS[check])

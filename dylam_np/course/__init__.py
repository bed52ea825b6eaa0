"""The notebooks' own figures and demonstrations, one module per chapter (``ch1.py``, ...):
what a chapter draws or runs to illustrate an equation, kept out of its cells so that a cell
reads as one idea. The equations themselves live in the package's other modules; these
helpers only call them and draw."""

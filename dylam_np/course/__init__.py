"""The notebooks' material, by chapter: each chapter's figures and demonstrations (``ch1.py``,
...; Algorithms 3 and 4 line by line in ``algorithm_tables.py``), kept out of its cells so that
a cell reads as one idea; the build-it-yourself checkers (``exercises/``), their written-out
solutions (``solutions/``) and the worked answers to the open questions (``answers/``). The
equations themselves live in the layers below; these helpers only call them and draw."""

"""A module of environments with a bug of its own: importing it raises ImportError (not a
missing package), as ``--env tests.raises_on_import:X-v0`` shows."""
raise ImportError("the module's own bug: a name it imports from itself was renamed")

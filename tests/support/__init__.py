"""Helpers shared by the tests (importable as ``support.<module>``: pytest puts ``tests/`` on
``sys.path``, since ``tests/conftest.py`` exists and ``tests/`` is not a package)."""

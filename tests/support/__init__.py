"""Helpers shared by the test directories, imported as ``support.<module>`` (pytest puts
``tests/`` on sys.path: it holds the top-level conftest.py and no ``__init__.py``)."""

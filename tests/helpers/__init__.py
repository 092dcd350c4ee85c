"""Shared builders of the tests: scenes, packings and helpers that several test modules use.

Imported as ``helpers.<module>``: ``tests/conftest.py`` puts the tests folder on ``sys.path``
(pytest runs with ``--import-mode=importlib``, which adds no folder itself). No module here is
named ``test_*``, so pytest collects none of them.
"""

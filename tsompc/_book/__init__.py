"""The book's own tooling, apart from the science package: nothing in :mod:`tsompc` imports it.

:mod:`tsompc._book.notebooks` re-executes the chapters in place and records their wall times
(``python -m tsompc._book.notebooks [NAME ...]``).
"""

"""Fixtures (helpers live in tests/support.py)."""

from support import hub, procs  # noqa: F401 - fixtures

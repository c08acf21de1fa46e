"""Fixtures (helpers live in tests/support.py)."""

from tests.support import hub, procs  # noqa: F401 - fixtures

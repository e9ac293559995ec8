"""Test-suite wide markers: every browser end-to-end test (tests/e2e) is ``slow``.

They drive a real ``anima studio`` subprocess with Chromium, so ``pytest -m "not slow"``
(``make test-fast``) leaves them out; other slow tests carry ``@pytest.mark.slow``
themselves.
"""

from pathlib import Path

import pytest

E2E = Path(__file__).parent / "e2e"


def pytest_collection_modifyitems(config, items):
    for item in items:
        if E2E in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.slow)

"""The compiled tick must be there where the build is required (CI sets QPOSC_REQUIRE_CORE=1), so
that a failed build of osc._core fails the run instead of silently skipping tests/test_core.py."""

import os

import pytest

from osc import core as corelib


def test_extension_is_built_where_required():
    if os.environ.get("QPOSC_REQUIRE_CORE") != "1":
        pytest.skip("QPOSC_REQUIRE_CORE is not set (the compiled tick is optional)")
    assert corelib._core is not None, f"osc._core not built: {corelib._IMPORT_ERROR}"
    ok, why = corelib.available()
    assert ok, why

"""Fixtures of the gait tests that run CalculiX."""

from __future__ import annotations

import shutil

import pytest


@pytest.fixture(scope="module")
def ccx_installed():
    if shutil.which("ccx") is None:
        pytest.fail("CalculiX 'ccx' is not installed: `make test` installs calculix-ccx "
                    "(Makefile APT_PACKAGES)")

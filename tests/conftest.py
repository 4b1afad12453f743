"""Shared pytest hooks: the header names the package under test (CI checks that the Quick start's
tests import the installed package, not the source tree)."""

from __future__ import annotations

from pathlib import Path

import underactuated


def pytest_report_header(config):
    return f"underactuated under test: {Path(underactuated.__file__).parent}"

"""Shared helpers of the navrl Python tests."""

from __future__ import annotations

import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    """The repository root (configs/, crates/, python/)."""
    return REPO

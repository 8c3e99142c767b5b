"""Shared fixtures: the repository root, the shared data folder, free loopback ports."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def repo_root() -> Path:
    return REPO


@pytest.fixture
def pcl_dir() -> Path:
    """The real PCL captures in ../shared/data/pcl, or a skip with the reason."""
    path = SHARED_DATA / "pcl"
    if not path.is_dir():
        pytest.skip(f"real captures not found at {path} (a user's clone has no ../shared)")
    return path


@pytest.fixture
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])

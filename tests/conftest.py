"""Shared set-up: the tests folder on sys.path (for paths.py and the numpy oracle), and
no test ever touches the user's kernel or decider cache."""
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    os.environ.setdefault("SDFC_CACHE_DIR", str(tmp_path_factory.mktemp("sdfc-cache")))
    yield

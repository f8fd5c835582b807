"""Shared fixtures: where the paper's scenes are, and the numpy oracle on sys.path."""
import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
SHARED = ROOT.parent / "shared"
SEED = SHARED / "seed-scenes"
sys.path.insert(0, str(TESTS))


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Never touch the user's kernel or decider cache from tests."""
    os.environ.setdefault("SDFC_CACHE_DIR", str(tmp_path_factory.mktemp("sdfc-cache")))
    yield


def seed_scene(name: str) -> Path:
    path = SEED / "scenes" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"paper scenes not found at {SEED}")
    return path


def seed_reference(name: str) -> Path:
    path = SEED / "reference" / f"{name}.png"
    if not path.exists():
        pytest.skip(f"paper reference images not found at {SEED}")
    return path

"""Where things are, for every test: the repo, ../shared and the paper's scenes."""
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
SHARED = ROOT.parent / "shared"
SEED = SHARED / "seed-scenes"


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

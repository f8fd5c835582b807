"""Quality presets parse, order before --set, and render."""
import numpy as np
import pytest

from accuracy_scenes import TEST_SCENE, small_scene
from sdfc.api import render_scene
from sdfc.cli.main import build_parser
from sdfc.cli.options import overrides_from
from sdfc.language import apply_overrides
from sdfc.language.errors import SdfcError
from sdfc.language.quality import PRESETS, QUALITY_NAMES, preset
from sdfc.language.model import Settings


def test_presets_set_the_same_fields():
    fields = {frozenset(p) for p in PRESETS.values()}
    assert len(fields) == 1
    assert QUALITY_NAMES == ("draft", "default", "high", "reference")
    d = Settings()
    assert all(getattr(d, k) == v for k, v in PRESETS["default"].items())


@pytest.mark.parametrize("name", QUALITY_NAMES)
def test_preset_renders(name):
    scene = apply_overrides(small_scene(), preset(name)).with_settings(width=24, height=18)
    rgb = render_scene(scene, threads=2).rgb
    assert not np.isnan(rgb).any() and rgb.max() > 0


def test_cli_quality_then_set(tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text(TEST_SCENE)
    parser = build_parser()
    args = parser.parse_args(["render", str(path), "-o", "x.png", "--quality", "draft", "--set", "samples=3"])
    over = overrides_from(args)
    assert over["samples"] == 3  # --set wins over the preset
    assert over["hit_epsilon"] == PRESETS["draft"]["hit_epsilon"]
    args = parser.parse_args(["render", str(path), "-o", "x.png", "--quality", "high", "--spp", "1"])
    assert overrides_from(args)["samples"] == 1


def test_unknown_quality():
    with pytest.raises(SdfcError, match="unknown quality 'best'"):
        preset("best")

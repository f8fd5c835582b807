"""`sdfc tradeoff` in a subprocess on a small scene: a table, one row per setting."""
import os
import subprocess
import sys

from accuracy_scenes import TEST_SCENE


def sdfc(*args, cwd):
    env = dict(os.environ)
    env.pop("SDFC_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120)


def test_tradeoff_prints_the_table(tmp_path):
    (tmp_path / "scene.sdf").write_text(TEST_SCENE)
    r = sdfc("tradeoff", "scene.sdf", "--width", 32, "--height", 24, "--runs", 1, "--reference-samples", 4,
             "--knob", "hit_epsilon", "--knob", "normal_method", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    head = next(i for i, l in enumerate(lines) if l.startswith("knob"))
    rows = [l.split() for l in lines[head + 1:]]
    assert rows[0][:2] == ["default", "default"]
    knobs = [row[0] for row in rows]
    assert knobs.count("hit_epsilon") == 3 and knobs.count("normal_method") == 2  # the default is row 0
    for row in rows:
        assert float(row[2]) > 0  # ms
    assert sorted(os.listdir(tmp_path)) == ["scene.sdf"]  # writes nothing


def test_tradeoff_errors(tmp_path):
    (tmp_path / "scene.sdf").write_text(TEST_SCENE)
    r = sdfc("tradeoff", "scene.sdf", "--knob", "epsilon", cwd=tmp_path)
    assert r.returncode == 1 and "unknown knob 'epsilon'" in r.stderr
    r = sdfc("tradeoff", "scene.sdf", "--width", 32, cwd=tmp_path)
    assert r.returncode == 1 and "both --width and --height" in r.stderr

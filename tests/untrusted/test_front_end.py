"""Issue 14: untrusted scripts and JSON scenes end in a positioned SdfcError, in bounded
time, never in a crash, a hang or a traceback (the defects the fuzzing found)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from sdfc.language import SdfcError, load, parse_string
from sdfc.language import evaluate

MAT = "material { color (1, 0, 0) }"
CAM = '"camera": {"fov": 60, "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0}}'
OBJ = ('{"kind": "sphere", "position": {"x": 0, "y": 0, "z": -5}, "rotation": {"x": 0, "y": 0, "z": 0}, '
       '"color": {"x": 1, "y": 1, "z": 1}, "reflection": 0, "shininess": 1, "params": {"radius": 1}}')


def error_of(fn, *args, **kw) -> SdfcError:
    with pytest.raises(SdfcError) as info:
        fn(*args, **kw)
    return info.value


def sdfc(*args, cwd=None, timeout=60):
    proc = subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    return proc


# -- script front end --------------------------------------------------------------------


def test_long_operator_chains_evaluate():
    assert parse_string("let a = " + " + ".join(["1"] * 5000) + "\n") is not None
    s = parse_string("let a = " + " * ".join(["1"] * 5000) + f"\nsphere {{ radius a {MAT} }}\n")
    assert s.objects[0].node.params == (1.0,)
    s = parse_string("let v = (2, 3, 4)\nlet w = " + " - ".join(["v"] * 3000) + f"\nsphere {{ radius 1 position w {MAT} }}\n")
    assert s.objects[0].node.transform.offset == (2.0 - 2999 * 2.0, 3.0 - 2999 * 3.0, 4.0 - 2999 * 4.0)


def test_long_member_chain_is_a_positioned_error():
    err = error_of(parse_string, "let v = (1, 2, 3)\nlet a = v" + ".x" * 1000 + "\n", "m.sdf")
    assert (err.span.line, err.span.col) == (2, 9) and err.message == "'.x' needs a vector, got a number"
    assert len(str(err).splitlines()[1]) < 200  # the long line is shown clipped


def test_deep_nesting_across_includes_is_bounded(tmp_path):
    # Each file nests 90 groups (under the parser's 100), and includes the next inside.
    for k in range(5):
        inner = f'include "f{k + 1}.sdf"' if k < 4 else f"sphere {{ radius 1 {MAT} }}"
        (tmp_path / f"f{k}.sdf").write_text("group { " * 90 + inner + " }" * 90 + "\n")
    err = error_of(load, tmp_path / "f0.sdf")
    assert f"nested more than {evaluate.MAX_NESTING} deep" in err.message and err.span.line == 1


def test_unicode_line_separators_do_not_shift_lines():
    err = error_of(parse_string, f"# a \u2028 b \u2029 c \x85 d\nsphere {{ radius -1 {MAT} }}\n", "u.sdf")
    lines = str(err).splitlines()
    assert lines[0].startswith("u.sdf:2:17: error:") and "radius -1" in lines[1]


def test_a_name_with_odd_characters_is_shown_printable():
    err = error_of(parse_string, "let a = 1\n\x00\n", "n.sdf")
    assert err.span.line == 2 and "\x00" not in str(err)


@pytest.mark.parametrize("text, message", [
    ("box { extents (1e200, 1, 1) %s }", "'extents' is too large"),
    ("sphere { radius 1 position (1e13, 0, 0) %s }", "'position' is too large"),
    ("light { position (0, 0, 0) emission (1e300, 1, 1) }", "'emission' is too large"),
    ("group { scale 1e-7 sphere { radius 1 %s } }", "scale must be between 1e-06 and 1e+06"),
    ("group { scale 1e5 smooth_union { radius 1e10 sphere { radius 1 %s } } }", "the radius 1e+15 is too large"),
    ("render { max_distance 1e300 }", "'max_distance' is too large"),
])
def test_unrepresentable_values_are_rejected_where_written(text, message):
    err = error_of(parse_string, text.replace("%s", MAT), "v.sdf")
    assert message in err.message and err.span.line == 1 and err.span.col > 1


# -- includes ---------------------------------------------------------------------------


def test_include_fan_out_is_bounded_in_time(tmp_path):
    for k in range(41):
        body = f'include "f{k + 1}.sdf"\ninclude "f{k + 1}.sdf"\n' if k < 40 else "# the leaf\n"
        (tmp_path / f"f{k}.sdf").write_text(body)
    t = time.perf_counter()
    err = error_of(load, tmp_path / "f0.sdf")
    assert time.perf_counter() - t < 10
    assert f"more than {evaluate.MAX_INCLUDES:,} includes in all" in err.message


def test_statement_work_is_bounded(tmp_path):
    (tmp_path / "lets.sdf").write_text("".join(f"let a{k} = {k}\n" for k in range(1000)))
    (tmp_path / "main.sdf").write_text('for i in 0..5000 { include "lets.sdf" }\n')
    t = time.process_time()
    err = error_of(load, tmp_path / "main.sdf")
    assert time.process_time() - t < 10
    assert "too much work to evaluate" in err.message


def test_a_long_chain_in_a_fan_out_of_includes_is_bounded_work(tmp_path):
    # Found by bench/fuzz.py (seed 62327): a 3,000-operator chain run 1,024 times.
    for k in range(11):
        body = f'include "f{k + 1}.sdf"\ninclude "f{k + 1}.sdf"\n' if k < 10 else \
            "box { extents (1, 1, 1) rotation (" + " / ".join(["1"] * 3000) + f", 0, 0) {MAT} }}\n"
        (tmp_path / f"f{k}.sdf").write_text(body)
    t = time.process_time()
    err = error_of(load, tmp_path / "f0.sdf")
    assert time.process_time() - t < 5 and "too much work" in err.message


def test_a_warning_in_a_fan_out_of_includes_is_formatted_once(tmp_path, monkeypatch):
    # Found by bench/fuzz.py (seed 97222): 10,000 includes of a file with a plane whose
    # normal is not unit spent 3.7 s of CPU (the hang limit is 5 s), a third of it
    # formatting the same warning again; a repeat is now a set lookup (2.1 s in all).
    for k in range(15):
        body = f'include "f{k + 1}.sdf"\ninclude "f{k + 1}.sdf"\n' if k < 14 else \
            f"plane {{ normal (1, 0.5, 1) {MAT} }}\ngroup {{ sphere {{ radius 1 {MAT} }} box {{ extents (1, 1, 1) {MAT} }} }}\n"
        (tmp_path / f"f{k}.sdf").write_text(body)
    formatted = []
    real_format = evaluate.format_diagnostic
    monkeypatch.setattr(evaluate, "format_diagnostic", lambda *a: formatted.append(a) or real_format(*a))
    t = time.process_time()
    err = error_of(load, tmp_path / "f0.sdf")
    assert time.process_time() - t < 5
    assert f"more than {evaluate.MAX_INCLUDES:,} includes in all" in err.message
    assert len(formatted) == 1  # the plane's warning, once for its thousands of runs
    (tmp_path / "f1.sdf").write_text('include "f14.sdf"\ninclude "f14.sdf"\n')  # 4 runs: loads
    scene = load(tmp_path / "f0.sdf")
    assert sum("normal (1, 0.5, 1)" in w for w in scene.warnings) == 1


def test_nested_groups_in_a_loop_are_bounded_work():
    text = "material m { color (1, 1, 1) }\nfor i in 0..100000 { " + "group { " * 60 + \
        "sphere { radius 1 material m }" + " }" * 60 + " }\n"
    t = time.process_time()
    err = error_of(parse_string, text)
    assert time.process_time() - t < 8 and "too much work" in err.message
    t = time.process_time()
    err = error_of(parse_string, "for i in 0..1000000 { let a = " + " + ".join(["1"] * 500) + " }\n")
    assert time.process_time() - t < 8 and "too much work" in err.message


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_include_of_a_device_or_fifo_fails_at_once(tmp_path):
    (tmp_path / "zero.sdf").symlink_to("/dev/zero")
    os.mkfifo(tmp_path / "pipe.sdf")
    (tmp_path / "main.sdf").write_text('include "zero.sdf"\n')
    err = error_of(load, tmp_path / "main.sdf")
    assert "outside the script's folder" in err.message  # /dev/zero is its real path
    err = error_of(load, tmp_path / "main.sdf", include_path=["/dev"])
    assert err.message == "cannot read 'zero.sdf': not a regular file"
    (tmp_path / "main.sdf").write_text('include "pipe.sdf"\n')
    t = time.perf_counter()
    err = error_of(load, tmp_path / "main.sdf")
    assert time.perf_counter() - t < 5 and err.message == "cannot read 'pipe.sdf': not a regular file"
    err = error_of(load, tmp_path / "pipe.sdf")  # as the scene itself, too
    assert err.message.endswith("not a regular file")


def test_include_outside_the_folder_never_shows_the_file(tmp_path):
    (tmp_path / "main.sdf").write_text('include "/etc/passwd"\n')
    err = error_of(load, tmp_path / "main.sdf")
    assert "root:" not in str(err) and "outside the script's folder" in err.message
    other = tmp_path / "lib"
    other.mkdir()
    (other / "secret.sdf").write_text("root:x:0:0:root:/root:/bin/bash\n")
    sub = tmp_path / "scenes"
    sub.mkdir()
    (sub / "main.sdf").write_text('include "../lib/secret.sdf"\n')
    err = error_of(load, sub / "main.sdf")
    assert "root:" not in str(err) and "outside the script's folder" in err.message
    # --include-path DIR allows it (and then it is the user's own file).
    err = error_of(load, sub / "main.sdf", include_path=[other])
    assert err.span.file.endswith("secret.sdf")
    (other / "ok.sdf").write_text(f"sphere {{ radius 1 {MAT} }}\n")
    (sub / "main.sdf").write_text('include "../lib/ok.sdf"\n')
    assert len(load(sub / "main.sdf", include_path=[other]).objects) == 1
    proc = sdfc("check", sub / "main.sdf", "--include-path", other)
    assert proc.returncode == 0, proc.stderr
    proc = sdfc("check", sub / "main.sdf")
    assert proc.returncode == 1 and "--include-path" in proc.stderr


def test_error_in_an_included_file_notes_where_it_was_included(tmp_path):
    (tmp_path / "inner.sdf").write_text("\nsphere { radius -1 %s }\n" % MAT)
    (tmp_path / "mid.sdf").write_text('\n\ninclude "inner.sdf"\n')
    (tmp_path / "main.sdf").write_text('include "mid.sdf"\n')
    lines = str(error_of(load, tmp_path / "main.sdf")).splitlines()
    assert lines[0].startswith(f"{tmp_path / 'inner.sdf'}:2:17: error:")
    assert lines[3:] == [f"{tmp_path / 'mid.sdf'}:3:9: note: included from here",
                         f"{tmp_path / 'main.sdf'}:1:9: note: included from here"]


# -- JSON scenes --------------------------------------------------------------------------


def write(tmp_path, text, name="s.json"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


@pytest.mark.parametrize("text, message, line, col", [
    (b'{"camera": {"fov": 60},\n "objects": [\xff]}', "invalid JSON: the file is not UTF-8 text", 2, 14),
    ('{%s,\n "objects": [{"kind": "sphere", "x": %s}]}' % (CAM, "9" * 400),
     "missing 'position'", 2, 14),
    ('{"camera": {"fov": 1%s,\n "position": 1}, "objects": []}' % ("0" * 5000),
     "'fov' must be a finite number", 1, 13),
    ('{"camera": {"fov": 1e999}, "objects": []}', "'fov' must be a finite number", 1, 13),
    ('{"camera": ' + "[" * 5000 + "]" * 5000 + ', "objects": []}', "invalid JSON: nested more than 64 levels deep",
     1, 11 + 64),
    ('{%s,\n "pointlights": 5, "objects": []}' % CAM, "'pointlights' must be a list, got a number", 2, 2),
    ('{%s,\n "objects": 3}' % CAM, "'objects' must be a list, got a number", 2, 2),
    ('{%s,\n "objects": [%s,\n  %s]}' % (CAM, OBJ, OBJ.replace('"radius": 1', '"radius": "big"')),
     "expected a number for 'radius', got a string", 3, 3 + OBJ.index('"radius"')),
    ('{%s,\n "objects": [%s,\n  %s]}' % (CAM, OBJ, OBJ.replace('"kind": "sphere"', '"kind": "blob"')),
     "object 1: unknown kind 'blob'", 3, 4),
    ('{%s,\n "objects": [\n%s]}' % (CAM, OBJ.replace('"radius": 1', '"radius": 1e200')),
     "object 0: sphere radius 1e+200 is beyond the renderer's 32-bit range (at most 3.40282e+38)", 3, 176),  # at the value
    ('{%s,\n "objects": [\n%s]}' % (CAM.replace('"fov": 60', '"fov": true'), OBJ),
     "expected a number for 'fov', got a boolean", 1, 13),
])
def test_json_defects_are_positioned_errors(tmp_path, text, message, line, col):
    err = error_of(load, write(tmp_path, text))
    assert err.message == message
    assert (err.span.line, err.span.col) == (line, col)
    assert len(str(err).splitlines()) == 3


def test_json_object_count_is_limited(tmp_path):
    n = evaluate.MAX_OBJECTS + 1
    path = write(tmp_path, '{%s, "objects": [%s]}' % (CAM, ",".join([OBJ] * n)))
    err = error_of(load, path)
    assert f"the limit is {evaluate.MAX_OBJECTS:,}" in err.message


def test_minified_json_loads_in_linear_time(tmp_path):
    def seconds(n, runs):
        path = write(tmp_path, '{%s, "objects": [%s]}' % (CAM, ",".join([OBJ] * n)), f"m{n}.json")
        best = float("inf")
        for _ in range(runs):  # the least CPU time of a few: a shared machine's noise only adds
            t = time.process_time()
            assert len(load(path).objects) == n
            best = min(best, time.process_time() - t)
        return best

    small, big = seconds(5000, 3), seconds(40000, 2)
    # 8x the objects: linear is ~8x, quadratic 64x; 20x leaves room for a loaded machine
    # (a CI run beside other work measured 13.4x once with single runs)
    assert big < 20 * small + 0.5, (small, big)


# -- the command line ---------------------------------------------------------------------


def test_cli_set_takes_the_language_vector_syntax(tmp_path):
    (tmp_path / "a.sdf").write_text(f"light {{ position (0, 5, 5) emission (1, 1, 1) }}\nsphere {{ radius 1 {MAT} }}\n")
    proc = sdfc("dump", "a.sdf", "--set", "background=(0.2,0.3,0.5)", cwd=tmp_path)
    assert proc.returncode == 0 and "0.2, 0.3, 0.5" in proc.stdout, proc.stderr
    proc = sdfc("plan", "a.sdf", "--set", "background=(0.2,0.3,0.5)", "--set", "max_distance=2*50", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    proc = sdfc("plan", "a.sdf", "--set", "background=(0.2,0.3", cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stderr == "sdfc: error: --set background must be a vector like (0, 0, 0), got '(0.2,0.3'\n"


def test_one_bad_flag_value_is_one_line(tmp_path):
    proc = sdfc("render", "a.sdf", "--width", "abc", cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stderr == "sdfc: error: argument --width: invalid int value: 'abc' (see 'sdfc render --help')\n"


def test_plan_names_the_resolved_target(tmp_path):
    from sdfc.compiler.jit import resolve_target

    (tmp_path / "a.sdf").write_text(f"sphere {{ radius 1 {MAT} }}\n")
    proc = sdfc("plan", "a.sdf", "--target", "native", cwd=tmp_path)
    assert proc.returncode == 0 and f"target {resolve_target('native')}\n" in proc.stdout


def test_help_names_files_that_exist():
    import re

    import sdfc

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the checkout
    named = re.findall(r'"([\w/]+\.sdf)"', sdfc.__doc__)
    assert named and all(os.path.exists(os.path.join(root, n)) for n in named)


@pytest.mark.parametrize("where", ["/proc/self/status.png", "/sys/kernel/x.png", "/proc/nope/x.png"])
def test_output_under_proc_or_sys_is_a_clean_error(tmp_path, where):
    if not os.path.isdir(where.split("/")[1] and "/" + where.split("/")[1]):
        pytest.skip("no such file system here")
    (tmp_path / "a.sdf").write_text(f"sphere {{ radius 1 {MAT} }}\n")
    proc = sdfc("render", "a.sdf", "-o", where, "--width", 8, "--height", 6, "--quiet", cwd=tmp_path)
    assert proc.returncode == 1 and proc.stderr.startswith("sdfc: error: cannot write"), proc.stderr

"""sdfc_abi.h against its ctypes mirror (sdfc.runtime.abi): every field's offset and size,
every struct's size and alignment, every constant. The field list is read from the
header itself, so a field added to the header and not to the mirror fails too."""
from __future__ import annotations

import ctypes
import re
import subprocess

import pytest

from sdfc.runtime import abi


def header_structs(text: str) -> dict:
    """{struct name: [field names in order]} from the header's ``typedef struct`` blocks."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out = {}
    for name, body, alias in re.findall(r"typedef struct (\w+)\s*\{(.*?)\}\s*(\w+);", text, flags=re.S):
        assert name == alias, f"typedef struct {name} ... {alias}"
        fields = []
        for decl in filter(None, (d.strip() for d in body.split(";"))):
            declarators = re.sub(r"^(const\s+)?\w+\s+", "", decl)
            for d in declarators.split(","):
                fields.append(re.search(r"(\w+)\s*(\[[^\]]*\])?\s*$", d.strip()).group(1))
        out[name] = fields
    return out


@pytest.fixture(scope="module")
def header_text(header_path):
    return header_path.read_text()


@pytest.fixture(scope="module")
def c_layout(tmp_path_factory, c_compiler, header_text):
    """What the C compiler says: {name: value} for every offset, size, alignment, macro."""
    lines = ["#include <stddef.h>", "#include <stdio.h>", '#include "sdfc_abi.h"', "int main(void) {"]
    for struct, fields in header_structs(header_text).items():
        lines.append(f'printf("{struct} %zu %zu\\n", sizeof({struct}), _Alignof({struct}));')
        for f in fields:
            lines.append(
                f'printf("{struct}.{f} %zu %zu\\n", offsetof({struct}, {f}), sizeof((({struct} *)0)->{f}));'
            )
    for macro in abi.CONSTANTS:
        lines.append(f'printf("{macro} %d\\n", (int)({macro}));')
    for sym in ("SDFC_SYM_MARCH", "SDFC_SYM_SHADOW", "SDFC_SYM_NORMAL"):
        lines.append(f'printf("{sym} %s\\n", {sym});')
    lines += ["return 0;", "}"]
    folder = tmp_path_factory.mktemp("abi")
    src = folder / "layout.c"
    src.write_text("\n".join(lines) + "\n")
    exe = c_compiler(src, folder / "layout", "-std=c11")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {name: rest.split() for name, _, rest in (line.partition(" ") for line in out.splitlines())}


def test_every_header_struct_is_mirrored_field_for_field(header_text):
    structs = header_structs(header_text)
    assert set(structs) == set(abi.STRUCTS)
    for name, fields in structs.items():
        assert [f for f, _ in abi.STRUCTS[name]._fields_] == fields, name


def test_offsets_and_sizes_agree_with_the_c_compiler(c_layout):
    for name, cls in abi.STRUCTS.items():
        size, align = (int(x) for x in c_layout[name])
        assert ctypes.sizeof(cls) == size, name
        assert ctypes.alignment(cls) == align, name
        for field, _ in cls._fields_:
            offset, fsize = (int(x) for x in c_layout[f"{name}.{field}"])
            desc = getattr(cls, field)
            assert (desc.offset, desc.size) == (offset, fsize), f"{name}.{field}"


def test_constants_agree(c_layout):
    for macro, value in abi.CONSTANTS.items():
        assert int(c_layout[macro][0]) == value, macro
    assert c_layout["SDFC_SYM_MARCH"] == [abi.SYM_MARCH]
    assert c_layout["SDFC_SYM_SHADOW"] == [abi.SYM_SHADOW]
    assert c_layout["SDFC_SYM_NORMAL"] == [abi.SYM_NORMAL]


def test_library_reports_the_header_version(runtime):
    assert runtime.lib.sdfc_abi_version() == abi.ABI_VERSION


def test_llvm_types_agree_with_the_c_compiler(c_layout, header_text):
    """The compiler's LLVM mirrors (derived from the ctypes classes, compiler/abi_types.py)
    under the JIT's data layout: every struct's size and every field's offset are the
    header's, so a kernel reads and writes the fields the runtime means."""
    from sdfc.compiler import abi_types, jit

    td = jit.target_machine("avx2").target_data
    structs = header_structs(header_text)
    assert set(abi_types.STRUCTS) == set(structs)
    for name, ty in abi_types.STRUCTS.items():
        size, _ = (int(x) for x in c_layout[name])
        assert ty.get_abi_size(td) == size, name
        assert len(ty.elements) == len(structs[name]), name
        for i, field in enumerate(structs[name]):
            offset, fsize = (int(x) for x in c_layout[f"{name}.{field}"])
            assert ty.get_element_offset(td, i) == offset, f"{name}.{field}"
            assert ty.elements[i].get_abi_size(td) == fsize, f"{name}.{field}"
    assert abi_types.RAYS_FIELDS == tuple(structs["sdfc_rays"])
    assert abi_types.FRAME_FIELDS == tuple(structs["sdfc_frame"])


_C_TYPES = {
    "int": ctypes.c_int, "const sdfc_frame *": ctypes.POINTER(abi.Frame),
    "float *": ctypes.POINTER(ctypes.c_float), "sdfc_stats *": ctypes.POINTER(abi.Stats),
    "uint32_t *": ctypes.POINTER(ctypes.c_uint32), "uint8_t *": ctypes.POINTER(ctypes.c_uint8),
    "const sdfc_aov_out *": ctypes.POINTER(abi.AovOut),
    "const volatile int32_t *": ctypes.POINTER(ctypes.c_int32),
    "void": None, "float": ctypes.c_float, "const unsigned char *": ctypes.c_char_p, "size_t": ctypes.c_size_t,
    "const char *const *": ctypes.POINTER(ctypes.c_char_p), "uint64_t *": ctypes.POINTER(ctypes.c_uint64),
    "void * *": ctypes.POINTER(ctypes.c_void_p), "char *": ctypes.c_char_p, "void *": ctypes.c_void_p,
    "const float *": ctypes.POINTER(ctypes.c_float), "unsigned char *": ctypes.POINTER(ctypes.c_uint8),
    "int64_t": ctypes.c_int64, "int64_t *": ctypes.POINTER(ctypes.c_int64),
    "const double *": ctypes.POINTER(ctypes.c_double), "double *": ctypes.POINTER(ctypes.c_double),
}


def header_functions(text: str) -> dict:
    """{name: (return type, [parameter types])} of every exported prototype in the header,
    each type spelled like ``const sdfc_frame *``."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out = {}
    for ret, name, params in re.findall(r"^(int64_t|int|void)\s+(sdfc_\w+)\s*\(([^)]*)\)\s*;", text, flags=re.M):
        types = []
        for p in params.split(","):
            p = " ".join(p.split())
            if p and p != "void":
                t = re.sub(r"\s*\w+$", "", p)  # drop the parameter's name
                types.append(re.sub(r"\s*\*", " *", t).strip())
        out[name] = (ret, types)
    return out


def test_every_header_function_is_described_with_its_signature(header_text):
    """abi.FUNCTIONS (what ctypes calls with) against every prototype of the header:
    sdfc_render_region is there beside sdfc_render, with the same outputs."""
    funcs = header_functions(header_text)
    assert set(funcs) == set(abi.FUNCTIONS) >= {"sdfc_render", "sdfc_render_aov", "sdfc_render_region", "sdfc_abi_version"}
    for name, (ret, params) in funcs.items():
        restype, argtypes = abi.FUNCTIONS[name]
        assert restype is _C_TYPES[ret], name
        assert [_C_TYPES[p] for p in params] == argtypes, name


def test_every_host_function_is_described_with_its_signature(header_path):
    """host.h (object loader, CPU features, 8-bit encoding, hierarchy build) against abi.HOST_FUNCTIONS,
    and its SDFC_CPU_* bits against abi.CPU_BITS."""
    text = (header_path.parent / "host.h").read_text()
    funcs = header_functions(text)
    assert set(funcs) == set(abi.HOST_FUNCTIONS)
    for name, (ret, params) in funcs.items():
        restype, argtypes = abi.HOST_FUNCTIONS[name]
        assert restype is _C_TYPES[ret], name
        assert [_C_TYPES[p] for p in params] == argtypes, name
    bits = {m.lower(): int(v) for m, v in re.findall(r"#define SDFC_CPU_(\w+) (\d+)", text)}
    assert bits == abi.CPU_BITS

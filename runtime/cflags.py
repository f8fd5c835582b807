"""How the C runtime is compiled: one list for setup.py's extension and `sdfc compile`.

setup.py reads this file by path (before sdfc is installed); compiler/aot.py imports it,
so the runtime linked into a compiled scene is built with the very flags of the one the
Python package loads, and its shading rounds the same. ``EXTENSION_EXTRA`` are the flags
setuptools adds to an extension that matter for code generation; AOT adds them itself.
"""

#: The runtime library's C sources (aot_main.c is the standalone program's main). The
#: *_f64.c units compile camera.c, scratch.c and shade.c again with REAL double (real.h)
#: for f64 frames.
SOURCES = ("sdfc_runtime.c", "pool.c", "camera.c", "scratch.c", "shade.c",
           "camera_f64.c", "scratch_f64.c", "shade_f64.c")
#: Compiled into the Python package's library only (runtime/host.h: the kernel object
#: loader, CPU features, 8-bit encoding, the compiler's hierarchy build): what a compiled
#: scene's program does not need.
HOST_SOURCES = ("host.c", "tree.c")
AOT_MAIN = "aot_main.c"
SCENE_HEADER = "sdfc_scene.h"

CFLAGS = ("-O3", "-std=c11", "-mavx2", "-mfma", "-pthread", "-fno-math-errno")
WARNINGS = ("-Wall", "-Wextra")
EXTENSION_EXTRA = ("-fPIC", "-fwrapv", "-DNDEBUG")
LIBS = ("-pthread", "-lm")

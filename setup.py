"""Builds the C runtime as a plain shared library (no CPython API) inside the package.

It is declared as an Extension only so that setuptools compiles and installs it with
the rest of the package; sdfc loads it with ctypes, never imports it.
"""
from setuptools import Extension, setup

runtime = Extension(
    "sdfc.runtime._libsdfc",
    sources=["runtime/sdfc_runtime.c", "runtime/pool.c", "runtime/camera.c", "runtime/scratch.c", "runtime/shade.c"],
    include_dirs=["runtime"],
    extra_compile_args=["-O3", "-std=c11", "-mavx2", "-mfma", "-pthread", "-fno-math-errno"],
    extra_link_args=["-pthread", "-lm"],
)

setup(ext_modules=[runtime])

"""Builds the C runtime as a plain shared library (no CPython API) inside the package.

It is declared as an Extension only so that setuptools compiles and installs it with
the rest of the package; sdfc loads it with ctypes, never imports it. Its flags are
runtime/cflags.py's, which `sdfc compile` uses too.
"""
import runpy

from setuptools import Extension, setup

flags = runpy.run_path("runtime/cflags.py")

runtime = Extension(
    "sdfc.runtime._libsdfc",
    sources=[f"runtime/{name}" for name in (*flags["SOURCES"], *flags["HOST_SOURCES"])],
    include_dirs=["runtime"],
    extra_compile_args=[*flags["CFLAGS"], *flags["WARNINGS"]],
    extra_link_args=list(flags["LIBS"]),
)

setup(ext_modules=[runtime])

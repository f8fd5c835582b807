"""``--timings``: one breakdown of where a command's time went, the same for every command.

Stages are printed in pipeline order, only those that ran: a kernel-cache hit has no
IR build, verify, optimize or codegen line, and its ``cache`` line says ``hit``.
"""
from __future__ import annotations

import sys

STAGES = (
    ("parse", "parse+check"), ("plan", "plan"), ("cache", "cache"), ("ir", "IR build"),
    ("verify", "verify"), ("optimize", "optimize"), ("codegen", "codegen"), ("load", "load"),
    ("link", "link"), ("render", "render"), ("write", "write"),
)


def print_timings(timings: dict, file=None) -> None:
    file = file or sys.stderr
    total = 0.0
    for key, name in STAGES:
        if key not in timings:
            continue
        sec = timings[key]
        total += sec
        note = ""
        if key == "cache":
            note = "  miss" if "ir" in timings else "  hit"
        print(f"{name:12s} {sec * 1e3:9.1f} ms{note}", file=file)
    print(f"{'total':12s} {total * 1e3:9.1f} ms", file=file)

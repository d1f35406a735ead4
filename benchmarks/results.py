"""Shared by the benchmark scripts: the machine line and adding a dated row to a table
of ``benchmarks/ARCHIVE.md`` (the current figure of ``benchmarks/RESULTS.md`` is updated by hand)."""
from __future__ import annotations

import os
import platform
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "ARCHIVE.md"


def machine() -> str:
    """Cores, CPU model and Python version of this machine."""
    cpuinfo = Path("/proc/cpuinfo")
    lines = cpuinfo.read_text().splitlines() if cpuinfo.exists() else []
    model = next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")),
                 platform.processor())
    return f"{os.cpu_count()} cores, {model}, Python {platform.python_version()}"


def append_row(section: str, preamble: str, row: str) -> None:
    """Add ``row`` after the last table row of ``section`` (a ``## `` heading) of ARCHIVE.md.

    A missing file or section is created with ``preamble`` (its text and the table header).
    """
    text = RESULTS.read_text() if RESULTS.exists() else "# Benchmarks\n"
    if section not in text:
        text = text.rstrip("\n") + f"\n\n{section}\n\n{preamble}"
    start = text.index(section)
    end = text.find("\n## ", start)
    end = len(text) if end < 0 else end
    last = text.rindex("\n|", start, end) + 1
    cut = text.find("\n", last) + 1 or len(text)
    RESULTS.write_text(text[:cut] + row + "\n" + text[cut:])

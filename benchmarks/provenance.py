"""What every benchmark records with its numbers: the commit, the machine, the date and the command."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from pifuzz_rllib.io.atomic import write_text


def commit() -> str:
    """The checkout's commit (with ``+changes`` if the tree differs from it), or ``unknown``."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True, cwd=here
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            cwd=here,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def machine() -> str:
    """Cores, CPU model, memory and OS of this machine."""
    cpuinfo = Path("/proc/cpuinfo")
    cpu = platform.processor()
    if cpuinfo.exists():
        cpu = next(
            (
                line.split(":", 1)[1].strip()
                for line in cpuinfo.read_text().splitlines()
                if line.startswith("model name")
            ),
            cpu,
        )
    memory = ""
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory = f", {os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE') / 2**30:.0f} GiB"
    return f"{os.cpu_count()} cores, {cpu}{memory}, {platform.system()} {platform.release()}"


def record(**results: Any) -> dict[str, Any]:
    """``results`` with the commit, machine, date and command line."""
    return {
        "commit": commit(),
        "machine": machine(),
        "date": datetime.date.today().isoformat(),
        "command": " ".join(["python", *sys.argv]),
        **results,
    }


def write_json(path: str | None, **results: Any) -> None:
    """Write ``record(**results)`` to ``path`` (atomically), if a path is given."""
    if path:
        write_text(path, json.dumps(record(**results), indent=2, default=float) + "\n")

"""Helpers of the sweep tests: the short spec, its rows, and the processes a sweep starts."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vinum_bt.sweep import expand, load_spec
from vinum_bt.sweep.results import RunRow

REPO = Path(__file__).resolve().parent.parent
SHORT = REPO / "tests" / "fixtures" / "sweep" / "short.yaml"
"""Two variants on a 3-vine row, 2 seeds: 4 runs of a few seconds each."""


def short_keys() -> list[str]:
    return [c.key for c in expand(load_spec(SHORT))]


def read_rows(out: Path) -> list[RunRow]:
    import json

    path = out / "results.jsonl"
    if not path.exists():
        return []
    return [RunRow.from_dict(json.loads(line)) for line in path.read_text().splitlines() if line.endswith("}")]


def start_sweep(out: Path, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """``vinum sweep SHORT --out OUT ARGS`` as a process of its own (the driver)."""
    command = [sys.executable, "-m", "vinum_bt", "sweep", str(SHORT), "--out", str(out), "--no-progress", *args]
    return subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for(check: Callable[[], Any], timeout: float, what: str) -> Any:
    """Poll ``check`` until it returns something truthy; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def processes() -> list[tuple[int, int, str]]:
    """(pid, parent pid, command line) of every live process (Linux /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z":  # a zombie is dead
            out.append((int(entry), int(fields[1]), cmdline))
    return out


def local_workers(driver_pid: int) -> list[int]:
    """The local executor's worker processes of a driver."""
    return [pid for pid, ppid, cmd in processes() if ppid == driver_pid and "spawn_main" in cmd]


def alive(pid: int) -> bool:
    return any(p == pid for p, _, _ in processes())

"""Start ``mobman ros2`` nodes as processes and follow what they say (for scripts and tests of the two sides).

:class:`NodeProcess` runs ``python -m mobman.cli ros2 ...`` with this interpreter, reads its output lines as they come,
waits for a line, and ends it (a kill -9 too, as a crash would).
"""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

from mobman.errors import MobmanError


class NodeProcess:
    """A ``mobman ros2`` node in its own process (``args``: what follows ``mobman ros2``)."""

    def __init__(self, *args: str, cwd: str | Path | None = None):
        self.args = args
        self.process = subprocess.Popen(
            [sys.executable, "-m", "mobman.cli", "ros2", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, text=True, cwd=cwd,
        )  # fmt: skip
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._queue.put(line.rstrip("\n"))

    def _drain(self) -> None:
        while not self._queue.empty():
            self.lines.append(self._queue.get())

    def wait_for(self, text: str, timeout_s: float) -> float:
        """Until the node says a line with ``text``: the seconds it took (a MobmanError after ``timeout_s``)."""
        start = time.monotonic()
        while time.monotonic() - start < timeout_s:
            try:
                line = self._queue.get(timeout=0.02)
            except queue.Empty:
                continue
            self.lines.append(line)
            if text in line:
                return time.monotonic() - start
        self._drain()
        said = "\n".join(self.lines[-20:])
        raise MobmanError(f"mobman ros2 {' '.join(self.args)} did not say {text!r} within {timeout_s:g} s; it said:\n"
                          f"{said}")  # fmt: skip

    def finish(self, timeout_s: float) -> int:
        """Its exit code, once it has ended (within ``timeout_s`` [s], else it is killed and a MobmanError says so)."""
        try:
            rc = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise MobmanError(f"mobman ros2 {' '.join(self.args)} did not end within {timeout_s:g} s") from None
        time.sleep(0.05)  # its last lines
        self._drain()
        return rc

    def kill(self) -> None:
        """kill -9, as a crash ends it (nothing if it has ended)."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)
        self._drain()

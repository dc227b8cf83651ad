"""Console output of C++ code (Pinocchio's URDF parser), captured at the file-descriptor level.

The output becomes part of an error or a warning instead of console noise (:class:`ParserOutput`).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from typing import Any

# ----------------------------------------------------------------------------------- console output
_CAPTURE_LOCK = threading.RLock()
_MAX_CAPTURED_BYTES = 1 << 16


@functools.cache
def _libc() -> Any:
    """The process's C library (to flush C stdio buffers), or None where ctypes cannot name it."""
    try:
        return ctypes.CDLL(None)
    except (OSError, TypeError):  # TypeError on Windows: no "current process" library
        return None


def _flush_c_streams() -> None:
    lib = _libc()
    if lib is not None:
        with contextlib.suppress(AttributeError, OSError):
            lib.fflush(None)


_STD_FDS = (1, 2)


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def _occupy(fd: int) -> None:
    """Point the closed descriptor ``fd`` at the null device."""
    null = os.open(os.devnull, os.O_WRONLY)
    if null != fd:
        os.dup2(null, fd)
        os.close(null)


def _flush_python_streams() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()


class ParserOutput:
    """What C++ code (Pinocchio's URDF parser, urdfdom) printed on the file descriptors 1 and 2.

    ``with output.capture(): ...`` points the descriptors 1 and 2 at a temporary file for the
    duration of the block (``os.dup``/``os.dup2``) and restores them in a ``finally`` clause, whatever
    the block raises. C stdio buffers and Python's ``sys.stdout``/``sys.stderr`` are flushed before
    and after, so that nothing printed before the block is captured and nothing printed inside it
    reaches the console later. This works whether or not pytest (or anything else) has replaced the
    descriptors or ``sys.stdout``: the block writes to whatever file the descriptors pointed at before
    only after they are restored. A closed descriptor is captured too and closed again afterwards.
    Captures are serialized by a lock; output that another thread writes to the descriptors during a
    capture is captured too. Only when no descriptor or temporary file can be opened does the block
    run uncaptured.
    """

    def __init__(self) -> None:
        self._chunks: list[str] = []

    @contextlib.contextmanager
    def capture(self) -> Iterator[None]:
        """Run the block with the file descriptors 1 and 2 captured; the output is kept for :meth:`text`."""
        with _CAPTURE_LOCK:
            _flush_python_streams()
            _flush_c_streams()
            closed = [fd for fd in _STD_FDS if not _is_open(fd)]
            saved: list[int] = []
            try:
                for fd in closed:  # occupy a closed descriptor, so that dup() cannot hand it out below
                    _occupy(fd)
                for fd in _STD_FDS:
                    saved.append(os.dup(fd))
                sink = tempfile.TemporaryFile()
            except OSError:  # no descriptors or no temporary directory left: run uncaptured
                for fd in saved:
                    os.close(fd)
                for fd in closed:
                    with contextlib.suppress(OSError):
                        os.close(fd)
                yield
                return
            with sink:
                try:
                    for fd in _STD_FDS:
                        os.dup2(sink.fileno(), fd)
                    yield
                finally:
                    _flush_c_streams()
                    _flush_python_streams()
                    for fd, copy in zip(_STD_FDS, saved):
                        os.dup2(copy, fd)
                        os.close(copy)
                    for fd in closed:  # closed it was, closed it is again
                        os.close(fd)
                    sink.seek(0)
                    self._chunks.append(sink.read(_MAX_CAPTURED_BYTES).decode("utf-8", "replace"))

    def text(self, limit: int = 800) -> str:
        """The captured output on one line: lines joined by " | ", urdfdom's "at line N in file.cpp" dropped."""
        lines = [ln.strip() for chunk in self._chunks for ln in chunk.splitlines()]
        joined = " | ".join(ln for ln in lines if ln and not ln.startswith("at line "))
        return joined if len(joined) <= limit else joined[:limit] + " ..."


def one_line(text: object) -> str:
    """``text`` with its lines joined by " | " (error messages are one line)."""
    return " | ".join(ln.strip() for ln in str(text).splitlines() if ln.strip())

"""Messages between the runner and its worker processes: pickled objects in length-prefixed frames on a pipe.

A frame is an 8-byte big-endian length followed by that many bytes of pickle. The sender writes whole frames
with blocking writes (``send``); the worker reads its jobs with blocking reads (``recv``); the runner reads
its workers' pipes without blocking, through ``FrameReader``, which keeps a partial frame until the rest
arrives. A process that dies in the middle of a frame leaves a partial frame, which is dropped with the
pipe (``FrameReader.partial`` says so).
"""

from __future__ import annotations

import os
import pickle
import struct
from typing import Any

__all__ = ["send", "recv", "FrameReader", "ChannelClosed"]

_HEADER = struct.Struct("!Q")
#: the largest frame accepted (bytes): far above any row (a row with a stored path is ~100 kB)
MAX_FRAME = 1 << 30


class ChannelClosed(EOFError):
    """The other end closed the pipe (between frames, or in the middle of one)."""


def send(fd: int, obj: Any) -> None:
    """Write ``obj`` as one frame to the file descriptor ``fd`` (blocking; BrokenPipeError when the reader is
    gone)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exactly(fd: int, n: int) -> bytes:
    parts, left = [], n
    while left:
        chunk = os.read(fd, left)
        if not chunk:
            raise ChannelClosed(f"pipe closed with {left} of {n} bytes unread")
        parts.append(chunk)
        left -= len(chunk)
    return b"".join(parts)


def recv(fd: int) -> Any:
    """The next frame's object from ``fd`` (blocking; ChannelClosed at the end of the pipe)."""
    (n,) = _HEADER.unpack(_read_exactly(fd, _HEADER.size))
    if n > MAX_FRAME:
        raise ChannelClosed(f"frame of {n} bytes announced (at most {MAX_FRAME}): the pipe is corrupt")
    return pickle.loads(_read_exactly(fd, n))


class FrameReader:
    """Non-blocking side of a pipe: ``feed(bytes)`` returns the objects of every frame completed so far."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Any]:
        self._buf += data
        out = []
        while len(self._buf) >= _HEADER.size:
            (n,) = _HEADER.unpack_from(self._buf)
            if n > MAX_FRAME:
                raise ChannelClosed(f"frame of {n} bytes announced (at most {MAX_FRAME}): the pipe is corrupt")
            end = _HEADER.size + n
            if len(self._buf) < end:
                break
            out.append(pickle.loads(bytes(self._buf[_HEADER.size:end])))
            del self._buf[:end]
        return out

    @property
    def partial(self) -> int:
        """Bytes of an unfinished frame held back (0 between frames)."""
        return len(self._buf)

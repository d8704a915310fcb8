"""One writer per dataset: an exclusive ``fcntl.flock`` on ``DIR/.pipescan.lock``.

The kernel drops the lock when the process ends, however it ends (SIGKILL included), so a stale
lock never needs cleaning by hand; the file itself stays and is harmless. A second writer is refused
at once (non-blocking), with the first writer's process id in the message.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from .manifest import LOCK


class DatasetLocked(RuntimeError):
    """Another process holds the dataset's lock."""


class DatasetLock:
    def __init__(self, run_dir):
        self.path = Path(run_dir) / LOCK
        self.fd = None

    def acquire(self) -> DatasetLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise DatasetLocked(f"another pipescan process (pid {pid}) is writing to {self.path.parent}; "
                                "wait for it to finish, or use another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None

    def __enter__(self):
        return self.acquire() if self.fd is None else self

    def __exit__(self, *exc):
        self.release()

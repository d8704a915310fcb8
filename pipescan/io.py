"""Atomic file writing: write to a temporary file beside the target, then rename.

A killed run leaves either the old file or the new one, never half of one (and, at worst, a hidden
temporary ``.<name>.XXXX<suffix>`` beside it, which ``--resume`` removes: :func:`remove_temp_files`).
Files get the usual permissions, ``0o666`` less the umask (``mkstemp`` alone would make them 0600).
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np


_UMASK = None


def file_mode() -> int:
    """``0o666`` less the process umask (read once)."""
    global _UMASK
    if _UMASK is None:
        _UMASK = os.umask(0o022)
        os.umask(_UMASK)
    return 0o666 & ~_UMASK


def is_temp_file(p: Path) -> bool:
    """Whether ``p`` looks like a temporary file of :func:`atomic_path` (``.<name>.<random>...``)."""
    n = p.name
    return n.startswith(".") and n.count(".") >= 2 and n != ".pipescan.lock"


def remove_temp_files(folder) -> list[Path]:
    """Remove the temporary files a killed writer left in ``folder``; return them."""
    folder = Path(folder)
    gone = []
    if folder.is_dir():
        for p in folder.iterdir():
            if p.is_file() and is_temp_file(p):
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
                gone.append(p)
    return gone


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix or path.suffix)
    try:
        os.fchmod(fd, file_mode())
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _finite(obj):
    """Standard JSON has no NaN or Infinity: write them as null (no value / no hit)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "f":  # vectorized: per-beam tables are the bulk of a frame's JSON
            out = obj.astype(object)
            out[~np.isfinite(obj)] = None
            return out.tolist()
        return obj.tolist() if obj.dtype.kind in "biu" else _finite(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def write_json(path, obj, indent: int | None = 2) -> None:
    """Write ``obj`` as standard JSON (NaN and infinities become null), atomically.

    ``indent=None`` writes one line with the C encoder, several times faster (per-frame files).
    """
    text = json.dumps(_finite(obj), indent=indent, default=_json_default, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n")


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_npz(path, **arrays) -> None:
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, **arrays)


def write_png(path, image: np.ndarray) -> None:
    """Write an 8- or 16-bit grey or RGB image as PNG (RGB order in, like skimage)."""
    import cv2

    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"PNG needs uint8 or uint16, got {img.dtype}")
    if img.ndim == 3:
        img = img[..., ::-1]  # OpenCV writes BGR
    # Huffman-only deflate: on the dark, noisy laser frames it is both faster (~38 vs ~48 ms for
    # 320 x 240 x 3 at 16 bit) and smaller (153 vs 186 KB) than the default filtered deflate
    params = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY]
    with atomic_path(path, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), img, params):
            raise OSError(f"could not write {path}")


def write_exr(path, channels: dict[str, np.ndarray]) -> None:
    """Write float32 channels (e.g. ``{"R": r, "G": g, "B": b}``) to an OpenEXR file."""
    import OpenEXR

    chans = {name: np.ascontiguousarray(arr, dtype=np.float32) for name, arr in channels.items()}
    # RLE: lossless, and on laser-dot frames (mostly black) about 2x faster than ZIP for ~15 %
    # more bytes (11 vs 20 ms, 169 vs 146 KB at 320 x 240 RGB float32)
    header = {"compression": OpenEXR.RLE_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path, suffix=".exr") as tmp, OpenEXR.File(header, chans) as f:
        f.write(str(tmp))


def read_exr(path) -> dict[str, np.ndarray]:
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        return {name: np.array(ch.pixels) for name, ch in f.channels().items()}


class WriteQueue:
    """File writes run in one background thread, in the order submitted, while the caller goes on.

    Why: a frame's PNG, EXR and NPZ compression and its JSON take about a quarter of the frame
    time here, and zlib and OpenCV release the GIL, so the writes overlap the next frame's
    single-threaded Python work. One thread keeps the order: a frame's JSON, submitted last, is
    written after its other files, so "the JSON exists" still means "the frame is complete".
    ``throttle(n)`` bounds the memory held by pending writes; the first failed write is raised
    there or in ``drain``. On leaving the ``with`` block every pending write finishes (so a run that
    fails keeps each frame whose files were submitted), and a write error is raised unless another
    exception is already on its way.
    """

    def __init__(self):
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="pipescan-write")
        self._futures = collections.deque()

    def submit(self, fn, *args, **kwargs) -> None:
        self._futures.append(self._pool.submit(fn, *args, **kwargs))

    def throttle(self, max_pending: int) -> None:
        """Wait until at most ``max_pending`` writes are queued; raise the first failed one."""
        while len(self._futures) > max_pending:
            self._futures.popleft().result()

    def drain(self) -> None:
        self.throttle(0)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self.drain()
            else:
                for f in self._futures:
                    f.exception()  # wait; the exception in flight wins
        finally:
            self._pool.shutdown(wait=True)
        return False

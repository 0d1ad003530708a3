"""Playback frame sources: a folder of images and a video file, frame k shown for t in
[k T, (k+1) T) (see `dlo_drake.perception.frame_sources`)."""

import logging
import math
import re
import threading
from pathlib import Path

import cv2
import numpy as np

from dlo_drake.perception.frame_source_base import (
    FrameSource,
    FrameSourceError,
    check_positive,
    open_capture,
)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm")

_log = logging.getLogger("dlo_drake.perception")


class _PlaybackSource(FrameSource):
    """Frame k = floor(t / frame_period) of a sequence, captured at k * frame_period."""

    def __init__(self, name: str, frame_period: float, loop: bool, max_age: float):
        super().__init__(name, max_age)
        check_positive(name, "the frame period", frame_period)
        if max_age < frame_period:
            raise FrameSourceError(
                f"{name}: max_age {max_age:g} s is shorter than the frame period "
                f"{frame_period:g} s (every frame would go stale before the next); expected "
                "max_age >= frame period"
            )
        self.frame_period = float(frame_period)
        self.loop = loop
        self._cached: tuple[int, np.ndarray | None] | None = None

    @property
    def frame_count(self) -> int | None:
        """How many frames the sequence holds (None while not yet known)."""
        raise NotImplementedError

    def _read(self, index: int) -> np.ndarray | None:
        """Frame `index` as RGBA; None if it is unreadable or past the end (which then sets
        frame_count)."""
        raise NotImplementedError

    def _newest(self, context):
        slot = math.floor(context.get_time() / self.frame_period + 1e-9)
        if slot < 0:
            return None, -math.inf
        for _ in range(2):  # Twice: a video's end may be found by this very read.
            count = self.frame_count
            index = slot
            if count is not None and slot >= count:
                if not self.loop or count == 0:
                    return None, (count - 1) * self.frame_period if count else -math.inf
                index = slot % count
            if self._cached is None or self._cached[0] != index:
                self._cached = (index, self._read(index))
            rgba = self._cached[1]
            if rgba is not None or self.frame_count is None or index < self.frame_count:
                return rgba, slot * self.frame_period
            self._cached = None
        return None, -math.inf


class ImageFolderSource(_PlaybackSource):
    """The images of a folder in natural order (frame_2 before frame_10), one per frame
    period. An unreadable file gives an empty image for its period (with a warning).

    Args:
        folder: the directory; files with the suffixes in IMAGE_SUFFIXES are frames.
        frame_period: s per frame.
        loop: start again after the last frame (else: empty images from then on).
        max_age: s, >= frame_period.
        name: for messages (default ``folder:<folder>``).
    """

    def __init__(
        self, folder, frame_period: float, loop: bool, max_age: float, name: str | None = None
    ):
        folder = Path(folder)
        name = name or f"folder:{folder}"
        if not folder.is_dir():
            raise FrameSourceError(f"{name}: no such directory {folder}")
        self.files = sorted(
            (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
            key=lambda p: _natural_key(p.name),
        )
        if not self.files:
            raise FrameSourceError(
                f"{name}: no image files in {folder}; expected {', '.join(IMAGE_SUFFIXES)}"
            )
        super().__init__(name, frame_period, loop, max_age)
        self._warned: set[Path] = set()

    @property
    def frame_count(self) -> int:
        return len(self.files)

    def _read(self, index):
        path = self.files[index]
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            if path not in self._warned:
                self._warned.add(path)
                _log.warning("%s: cannot read %s as an image; its frame is empty", self.name, path)
            return None
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)


class VideoFileSource(_PlaybackSource):
    """The frames of a video file (any container and codec OpenCV's FFmpeg reads), one per
    frame period (not at the file's own rate unless frame_period = 1 / `file_fps`).

    Args:
        path: the video file.
        frame_period: s per frame.
        loop: start again after the last frame (else: empty images from then on).
        max_age: s, >= frame_period.
        name: for messages (default ``video:<path>``).
    """

    def __init__(
        self, path, frame_period: float, loop: bool, max_age: float, name: str | None = None
    ):
        self.path = Path(path)
        name = name or f"video:{self.path}"
        if not self.path.is_file():
            raise FrameSourceError(f"{name}: no such video file {self.path}")
        self._capture = open_capture(str(self.path))
        if self._capture is None:
            raise FrameSourceError(f"{name}: OpenCV cannot read {self.path} as a video")
        self.file_fps = float(self._capture.get(cv2.CAP_PROP_FPS))  # The file's own rate, Hz.
        super().__init__(name, frame_period, loop, max_age)
        self._next = 0  # The index of the frame the capture reads next.
        self._count: int | None = None
        self._lock = threading.Lock()

    @property
    def frame_count(self) -> int | None:
        return self._count

    def _read(self, index):
        with self._lock:
            if self._capture is None:
                raise FrameSourceError(f"{self.name}: the source is closed")
            if index < self._next:
                self._capture.release()
                self._capture = open_capture(str(self.path))
                self._next = 0
            while self._next < index:
                if not self._capture.grab():
                    self._count = self._next
                    return None
                self._next += 1
            ok, bgr = self._capture.read()
            if not ok:
                self._count = self._next
                return None
            self._next += 1
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)

    def close(self):
        with self._lock:
            if self._capture is not None:
                self._capture.release()
                self._capture = None


def _natural_key(text: str):
    """Sort key comparing digit runs as numbers: frame_2 < frame_10."""
    parts = re.split(r"(\d+)", text)
    return [(0, int(part), "") if part.isdigit() else (1, 0, part) for part in parts]

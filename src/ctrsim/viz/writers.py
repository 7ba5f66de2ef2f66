"""Animation writers: a GIF streamed frame by frame (Pillow), an MP4 (the video extra)."""

from __future__ import annotations

import struct
from pathlib import Path
from types import ModuleType

import numpy as np

from ..extras import require

TRANSPARENT = 255  # the palette index that keeps the previous frame's pixel


def _palette() -> bytes:
    """A fixed 255-colour palette (a 6x6x6 colour cube and 39 grays) the frames are
    quantized to; the GIF's 256th entry, TRANSPARENT, is never a pixel's colour."""
    cube = [(r * 51, g * 51, b * 51) for r in range(6) for g in range(6) for b in range(6)]
    grays = [(v, v, v) for v in np.linspace(8, 248, 39).astype(int)]
    return bytes(np.array(cube + grays, np.uint8).ravel())


class GifWriter:
    """A looping animated GIF written one frame at a time (constant memory). Each frame
    after the first is stored as the rectangle of pixels that changed, the unchanged ones
    in it transparent, so frames that change little cost little."""

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float) -> None:
        from PIL import Image

        self.fh = open(path, "wb")  # noqa: SIM115 (closed in close())
        self.delay = max(2, round(100 / fps))  # GIF delays are in 1/100 s
        palette = _palette()
        self.palette = Image.new("P", (1, 1))
        self.palette.putpalette(palette)
        self.last: np.ndarray | None = None  # the previous frame's palette indices
        w, h = size
        self.fh.write(b"GIF89a" + struct.pack("<HHBBB", w, h, 0xF7, 0, 0) + palette + bytes(3))
        self.fh.write(b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")  # loop forever

    def add(self, frame: np.ndarray) -> None:
        """Append an (h, w, 3) uint8 frame."""
        from PIL import GifImagePlugin, Image

        index = np.asarray(Image.fromarray(frame).quantize(palette=self.palette,
                                                           dither=Image.Dither.NONE))  # fmt: skip
        x0 = y0 = 0
        part = index
        if self.last is not None:
            changed = index != self.last
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            if len(rows) == 0:  # nothing changed: one transparent pixel holds the delay
                rows, cols = np.array([0]), np.array([0])
            y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            part = np.where(changed[y0:y1, x0:x1], index[y0:y1, x0:x1], TRANSPARENT)
        self.last = index
        image = Image.fromarray(part.astype(np.uint8), mode="P")
        for chunk in GifImagePlugin.getdata(image, offset=(int(x0), int(y0)),
                                            duration=self.delay * 10, disposal=1,
                                            transparency=TRANSPARENT):  # fmt: skip
            self.fh.write(chunk)

    def close(self) -> None:
        """Write the trailer and close the file."""
        self.fh.write(b";")
        self.fh.close()


def ffmpeg() -> ModuleType:
    """The imageio_ffmpeg module, or an error with the install hint."""
    return require("imageio_ffmpeg", "video", "MP4 output (or write a .gif)")


class Mp4Writer:
    """An MP4 (H.264) through imageio-ffmpeg, the `video` extra."""

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float) -> None:
        self.gen = ffmpeg().write_frames(str(path), size, fps=fps, macro_block_size=1,
                                               quality=7)  # fmt: skip
        self.gen.send(None)

    def add(self, frame: np.ndarray) -> None:
        """Append an (h, w, 3) uint8 frame."""
        self.gen.send(np.ascontiguousarray(frame))

    def close(self) -> None:
        """Finish the file."""
        self.gen.close()

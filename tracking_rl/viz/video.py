"""Browser-playable episode videos: PyAV (FFmpeg's libraries) encoding RGB frames.

Format: **VP8 in WebM** (``video.codec=vp8``, the default): every Chromium and Firefox plays it in a ``<video>``
element, and this machine can write it. Alternatives: ``vp9`` (WebM, smaller, about as fast here) and ``h264``
(MP4, where an FFmpeg build has libx264). Why PyAV rather than OpenCV's ``VideoWriter``: OpenCV's FFmpeg backend in
``opencv-python-headless`` writes VP8 here too, but at about 40 frames/s at 640x480 (libvpx's default "good"
deadline, not settable through OpenCV) and it logs a tag warning on every file; PyAV (``av``, already installed
with ``supervision``) sets libvpx's realtime deadline and fastest fixed speed and writes several times faster
(``python -m tracking_rl.bench`` prints the annotate + encode rate).

Determinism: one encoder thread, libvpx's fixed speed (``cpu-used``) and FFmpeg's ``bitexact`` flags on the codec
and the container (no creation date, no library version string): the same frames give the same bytes
(``tests/test_viz.py``). Each file is written to a temporary name beside it and renamed when complete
(``tracking_rl.core.atomic``): a killed writer leaves no torn video.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from tracking_rl.core import atomic
from tracking_rl.core.config import ConfigError


@dataclass(frozen=True)
class Codec:
    encoder: str       # FFmpeg's encoder name
    container: str     # FFmpeg's muxer name
    suffix: str
    mime: str
    options: tuple     # encoder options, (key, value) pairs


CODECS = {
    # libvpx's realtime deadline at its fastest fixed speed (a positive cpu-used: no time-based speed adaptation,
    # so deterministic); 2 Mbit/s keeps the overlay text sharp at 640x480 (PSNR about 36 dB on rendered frames)
    "vp8": Codec("libvpx", "webm", ".webm", "video/webm", (("deadline", "realtime"), ("cpu-used", "16"), ("b", "2M"))),
    "vp9": Codec("libvpx-vp9", "webm", ".webm", "video/webm",
                 (("deadline", "realtime"), ("cpu-used", "8"), ("b", "2M"), ("row-mt", "0"))),
    "h264": Codec("libx264", "mp4", ".mp4", "video/mp4", (("preset", "veryfast"), ("crf", "20"))),
}


def available_codecs() -> list[str]:
    """The names of :data:`CODECS` whose encoder this FFmpeg build has."""
    have = av.codecs_available
    return [name for name, c in CODECS.items() if c.encoder in have]


def check_codec(name: str, key: str = "video.codec") -> Codec:
    """The codec ``name``, or a ``ConfigError`` naming ``key`` and listing what works here."""
    if name not in CODECS:
        raise ConfigError(f"{key}: expected one of {', '.join(CODECS)}, got {name!r}")
    if CODECS[name].encoder not in av.codecs_available:
        raise ConfigError(f"{key}: this FFmpeg build has no {CODECS[name].encoder} encoder for {name!r}; "
                          f"available here: {', '.join(available_codecs()) or 'none'}")
    return CODECS[name]


class VideoWriter:
    """Write RGB ``uint8`` frames ``[H, W, 3]`` to ``path`` (its suffix is the codec's), atomically.

    ``with VideoWriter(path, width, height, fps) as w: w.write(frame)``; frames must be ``height x width``
    (even sizes: YUV 4:2:0).
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float, codec: str = "vp8"):
        self.codec = check_codec(codec)
        self.path = Path(path)
        if self.path.suffix != self.codec.suffix:
            raise ValueError(f"video: {self.path} should end in {self.codec.suffix} for codec {codec!r}")
        if width % 2 or height % 2 or width <= 0 or height <= 0:
            raise ValueError(f"video: expected positive even frame sizes for YUV 4:2:0, got {width}x{height}")
        if not fps > 0:
            raise ValueError(f"video: expected a frame rate > 0, got {fps}")
        self.width, self.height, self.fps = int(width), int(height), float(fps)
        self.frames = 0
        self._atomic = None

    def __enter__(self) -> "VideoWriter":
        self._atomic = atomic.writing(self.path)
        tmp = str(self._atomic.__enter__())
        self._container = av.open(tmp, "w", format=self.codec.container,
                                  container_options={"fflags": "+bitexact"})
        rate = _rational(self.fps)
        stream = self._container.add_stream(self.codec.encoder, rate=rate, options=dict(self.codec.options))
        stream.width, stream.height, stream.pix_fmt = self.width, self.height, "yuv420p"
        stream.thread_count = 1
        stream.codec_context.flags |= av.codec.context.Flags.bitexact
        self._stream = stream
        return self

    def write(self, frame: np.ndarray) -> None:
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(f"video: expected uint8 frames of shape {(self.height, self.width, 3)}, got "
                             f"{frame.dtype} {frame.shape}")
        # OpenCV's SIMD RGB -> I420 (BT.601, what FFmpeg's decoder assumes) is about 5x swscale's single thread
        vf = av.VideoFrame.from_ndarray(cv2.cvtColor(frame, cv2.COLOR_RGB2YUV_I420), format="yuv420p")
        vf.pts = self.frames
        for packet in self._stream.encode(vf):
            self._container.mux(packet)
        self.frames += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                for packet in self._stream.encode():
                    self._container.mux(packet)
            self._container.close()
        finally:
            self._atomic.__exit__(exc_type, exc, tb)


def _rational(fps: float) -> Fraction:
    return Fraction(fps).limit_denominator(1001)


def read_video(path: str | Path) -> np.ndarray:
    """The decoded frames of a video, RGB ``uint8`` ``[N, H, W, 3]``."""
    with av.open(str(path)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    if not frames:
        raise ValueError(f"video: no frames in {path}")
    return np.stack(frames)


def video_info(path: str | Path) -> dict:
    """``codec``, ``width``, ``height``, ``frames`` and ``fps`` of a written video."""
    with av.open(str(path)) as container:
        s = container.streams.video[0]
        n = sum(1 for _ in container.decode(video=0))
        return {"codec": s.codec_context.name, "width": s.codec_context.width, "height": s.codec_context.height,
                "frames": n, "fps": float(s.average_rate) if s.average_rate else None}

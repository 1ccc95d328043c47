"""Rendered views to video files: one mp4 per camera, encoded as the dataset encodes the recorded PICO video.

The encoder settings are the feature spec's (``schemas/dataset/lerobot_g1.yaml`` ``videos[]``: the entry of that
camera, else the recorded head camera's): PyAV/FFmpeg encoder, pixel format, GOP, CRF, preset. Frames go from the
renderer's iterator straight into the encoders (one frame per camera held at a time). Each file is written under a
temporary name beside its final path and renamed into place only when every camera's file is complete, so a
failure leaves no partial video (``wbdata.io.atomic_path``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, cast

import av
import numpy as np

from wbdata.dataset.feature_spec import VideoDef, load_feature_spec
from wbdata.io import atomic_path
from wbdata.render.errors import RenderError

#: Largest denominator of a frame rate written as a fraction (29.97 Hz = 30000/1001).
RATE_DENOMINATOR = 1001


def video_def_for(camera: str) -> VideoDef:
    """The feature spec's encoding of ``camera`` (its ``videos[]`` entry, else the head camera's).

    Raises:
        RenderError: the spec has no video entry to take the encoding from.
    """
    videos = load_feature_spec().videos
    for wanted in (camera, "head"):
        for video in videos:
            if video.camera == wanted:
                return video
    if videos:
        return videos[0]
    raise RenderError("the dataset feature spec has no videos[] entry to take the video encoding from")


@dataclass(frozen=True)
class EncodedViews:
    """What :func:`encode_views` wrote.

    Attributes:
        files: camera -> mp4 path.
        frames: frames per file.
        fps: frame rate of the files, Hz.
    """

    files: dict[str, Path]
    frames: int
    fps: float


class _Encoder:
    def __init__(self, path: Path, video: VideoDef, width: int, height: int, rate: Fraction):
        self.container = av.open(str(path), mode="w", format="mp4")
        self.stream = cast(Any, self.container.add_stream(video.encoder, rate=rate, options=video.encoder_options()))
        self.stream.width, self.stream.height, self.stream.pix_fmt = width, height, video.pix_fmt
        self.shape = (height, width, 3)
        self.stream.time_base = 1 / rate
        self.pix_fmt = video.pix_fmt
        self.frames = 0

    def encode(self, rgb: np.ndarray) -> None:
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format=self.pix_fmt)
        frame.pts = self.frames
        for packet in self.stream.encode(frame):
            self.container.mux(packet)
        self.frames += 1

    def finish(self) -> None:
        for packet in self.stream.encode(None):
            self.container.mux(packet)
        self.container.close()

    def abort(self) -> None:
        with contextlib.suppress(Exception):  # an encoder in an error state: its temporary file is removed anyway
            self.container.close()


def encode_views(
    frames: Iterable[Mapping[str, np.ndarray]],
    paths: Mapping[str, str | Path],
    fps: float,
    *,
    on_frame: Callable[[int], Any] | None = None,
) -> EncodedViews:
    """Encode a stream of per-frame images ({camera: (H, W, 3) uint8}) into one mp4 per camera of ``paths``.

    Args:
        frames: e.g. :meth:`wbdata.render.renderer.RobotViewRenderer.render`; every item has every camera of
            ``paths``, all frames of a camera one size.
        paths: camera -> output mp4 path (written atomically).
        fps: frame rate, Hz.
        on_frame: called with the number of frames encoded so far (progress bars).

    Raises:
        RenderError: no frame, a missing camera or a changing size in the stream, or an encoder failure.
    """
    rate = Fraction(fps).limit_denominator(RATE_DENOMINATOR)
    if rate <= 0:
        raise RenderError(f"video frame rate must be positive, got {fps!r}")
    encoders: dict[str, _Encoder] = {}
    count = 0
    with contextlib.ExitStack() as stack:
        temps = {camera: stack.enter_context(atomic_path(path)) for camera, path in paths.items()}
        try:
            for count, images in enumerate(frames, start=1):
                for camera, tmp in temps.items():
                    rgb = images.get(camera)
                    if rgb is None:
                        raise RenderError(f"frame {count - 1}: no image of camera '{camera}'")
                    if camera not in encoders:
                        height, width = rgb.shape[:2]
                        encoders[camera] = _Encoder(tmp, video_def_for(camera), width, height, rate)
                    enc = encoders[camera]
                    if rgb.shape != enc.shape or rgb.dtype != np.uint8:
                        raise RenderError(
                            f"frame {count - 1}: camera '{camera}' image {rgb.shape} {rgb.dtype}, expected "
                            f"{enc.shape} uint8"
                        )
                    enc.encode(rgb)
                if on_frame is not None:
                    on_frame(count)
            if count == 0:
                raise RenderError("no frame to encode")
            for enc in encoders.values():
                enc.finish()
        except av.FFmpegError as exc:
            for enc in encoders.values():
                enc.abort()
            raise RenderError(f"encoding failed: {exc}") from None
        except BaseException:
            for enc in encoders.values():
                enc.abort()
            raise
    return EncodedViews({camera: Path(path) for camera, path in paths.items()}, count, float(rate))

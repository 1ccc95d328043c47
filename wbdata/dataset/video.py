"""Camera video features of a LeRobot v3.0 dataset: the source video resampled to the dataset's frames, re-encoded.

A video feature (``videos[]`` of ``schemas/dataset/lerobot_g1.yaml``) takes an episode's camera video
(``EpisodeInput.videos[camera]``, a :class:`wbdata.motion.VideoRef`) and writes, for each output frame ``t`` of the
episode, the source frame nearest in time to ``t / fps + offset_s`` (video time, s, since the video's first frame;
``offset_s`` = video time at the motion's ``t = 0``), re-encoded with PyAV (h264, yuv420p) into
``videos/<key>/chunk-CCC/file-FFF.mp4``. Episodes are appended to the open file one after another with
presentation times ``pts = frames already in the file`` in a ``1 / fps`` time base, so episode ``e`` spans
``[from_timestamp, to_timestamp) = [n_before / fps, (n_before + T) / fps)`` of the file: what lerobot 0.6.1 reads
(``videos/<key>/from_timestamp`` plus the frame's ``timestamp``, matched within its 1e-4 s tolerance). Files roll
over by size as lerobot does (before an episode, ``size + bytes_per_frame * T >= video_files_size_in_mb``).

Streaming: the decoder yields one source frame at a time and at most two (the bracketing pair) are held, so memory
does not depend on the video's length.

Statistics of the sampled frames: :mod:`wbdata.dataset.video_stats`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import av
import numpy as np

from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import VideoDef
from wbdata.dataset.metadata import VIDEO_PATH, FileCallback
from wbdata.dataset.video_stats import ChannelHistogram, sample_indices

VIDEO_NAMES = ["height", "width", "channels"]
#: A target time may lie this many source frame periods outside the decoded frames before it is an error.
MAX_GAP_SOURCE_FRAMES = 1.0


@dataclass(frozen=True)
class ResolvedVideo:
    """A video feature of a dataset: its definition and the frame size fixed by the first episode's video."""

    definition: VideoDef
    height: int
    width: int

    @property
    def key(self) -> str:
        return self.definition.key

    @property
    def camera(self) -> str:
        return self.definition.camera

    def info(self, fps: int) -> dict[str, Any]:
        """info.json ``features[key]`` (lerobot 0.6.1: dtype video, (H, W, 3), ``info`` as ``get_video_info``)."""
        d = self.definition
        return {
            "dtype": "video",
            "shape": [self.height, self.width, 3],
            "names": list(VIDEO_NAMES),
            "info": {
                "video.height": self.height,
                "video.width": self.width,
                "video.codec": av.codec.Codec(d.encoder, "w").canonical_name,
                "video.pix_fmt": d.pix_fmt,
                "video.fps": fps,
                "video.channels": 3,
                "has_audio": False,
                "video.g": d.gop,
                "video.crf": d.crf,
                "video.preset": d.preset,
                "is_depth_map": False,
                "unit": "1 (RGB, uint8 in the file; lerobot decodes to float in [0, 1])",
                "frame": "camera",
                "meaning": d.meaning,
            },
        }


def probe_video(path: str | Path, where: str) -> tuple[int, int]:
    """(height, width) of the first video stream of ``path``.

    Raises:
        DatasetError: missing file, not a video, or odd dimensions (yuv420p needs even ones); names ``where``.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{where}: video {path}: no such file")
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise DatasetError(f"{where}: video {path}: no video stream")
            stream = container.streams.video[0]
            height, width = int(stream.height), int(stream.width)
    except av.FFmpegError as exc:
        raise DatasetError(f"{where}: video {path}: unreadable: {exc}") from None
    if height <= 0 or width <= 0 or height % 2 or width % 2:
        raise DatasetError(f"{where}: video {path}: {width}x{height} px; yuv420p h264 needs even, positive sizes")
    return height, width


def nearest_source_frames(path: str | Path, times_s: np.ndarray, where: str) -> Iterator[Any]:
    """For each target time (s, video time since its first frame, increasing), the nearest source frame (an
    ``av.VideoFrame``; the same object again when it is the nearest to several targets), decoding the video once,
    front to back (at most two frames held).

    A tie between two frames goes to the later one. A target more than ``MAX_GAP_SOURCE_FRAMES`` source frame
    periods before the first or after the last frame is an error.

    Raises:
        DatasetError: unreadable video, or a target time the video does not cover (names ``where``, frame, times).
    """
    times_s = np.asarray(times_s, dtype=np.float64)
    try:
        container = av.open(str(path))
    except av.FFmpegError as exc:
        raise DatasetError(f"{where}: video {path}: unreadable: {exc}") from None
    with container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        rate = float(stream.average_rate or stream.base_rate or 30)
        gap = MAX_GAP_SOURCE_FRAMES / rate
        frames = (f for f in container.decode(stream) if f.pts is not None)
        try:
            prev = next(frames, None)
            if prev is None:
                raise DatasetError(f"{where}: video {path}: no decodable frame")
            t0 = float(prev.time)
            prev_t = 0.0
            cur = next(frames, None)
            cur_t = None if cur is None else float(cur.time) - t0
            for t, tau in enumerate(times_s):
                if tau < prev_t - gap:
                    raise DatasetError(
                        f"{where}: frame {t}: video time {tau:.4f} s is before the video {path} starts "
                        "(its offset_s places the motion before the first video frame)"
                    )
                while cur is not None and (prev_t + cur_t) / 2 <= tau:
                    prev, prev_t = cur, cur_t
                    cur = next(frames, None)
                    cur_t = None if cur is None else float(cur.time) - t0
                if cur is None and tau > prev_t + gap:
                    raise DatasetError(
                        f"{where}: frame {t}: video time {tau:.4f} s is after the last frame of video "
                        f"{path} ({prev_t:.4f} s): the video is shorter than the motion"
                    )
                yield prev
        except av.FFmpegError as exc:
            raise DatasetError(f"{where}: video {path}: decoding failed: {exc}") from None


@dataclass(frozen=True)
class VideoEpisode:
    """Where an episode landed in a video file, and its statistics (stat -> (3,) / count (1,))."""

    chunk_index: int
    file_index: int
    from_timestamp: float
    to_timestamp: float
    stats: dict[str, np.ndarray]


class RollingVideoWriter:
    """Appends episodes' frames to ``videos/<key>/chunk-CCC/file-FFF.mp4``, rolling over by size like lerobot."""

    def __init__(
        self,
        root: Path,
        video: ResolvedVideo,
        fps: int,
        *,
        max_mb: int,
        chunks_size: int,
        quantiles: Sequence[float],
        quantile_keys: Sequence[str],
        on_file: FileCallback | None = None,
    ):
        self.root, self.video, self.fps = root, video, int(fps)
        self.max_bytes = max_mb * 1024 * 1024
        self.chunks_size = chunks_size
        self.quantiles, self.quantile_keys = tuple(quantiles), tuple(quantile_keys)
        self.on_file = on_file
        self.chunk_index, self.file_index = 0, 0
        self._container: Any = None
        self._stream: Any = None
        self._frames_in_file = 0
        self.files_written: list[str] = []

    @property
    def current_path(self) -> Path:
        return self.root / VIDEO_PATH.format(
            video_key=self.video.key, chunk_index=self.chunk_index, file_index=self.file_index
        )

    def _rolls_over(self, num_frames: int) -> bool:
        if self._container is None or not self._frames_in_file:
            return False
        size = self.current_path.stat().st_size
        return size + size / self._frames_in_file * num_frames >= self.max_bytes

    def _open(self) -> None:
        d = self.video.definition
        path = self.current_path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._container = av.open(str(path), mode="w", format="mp4")
        stream = self._container.add_stream(d.encoder, rate=self.fps, options=d.encoder_options())
        stream.width, stream.height, stream.pix_fmt = self.video.width, self.video.height, d.pix_fmt
        stream.time_base = Fraction(1, self.fps)
        self._stream = stream
        self._frames_in_file = 0

    def append(self, source: str | Path, offset_s: float, num_frames: int, where: str) -> VideoEpisode:
        """Write the episode's ``num_frames`` frames (frame t = source frame nearest ``t / fps + offset_s``).

        Raises:
            DatasetError: the video is unreadable, of another size than the dataset's, or does not cover the episode.
        """
        height, width = probe_video(source, where)
        if (height, width) != (self.video.height, self.video.width):
            raise DatasetError(
                f"{where}: video {source} is {width}x{height} px, the dataset's {self.video.key} "
                f"{self.video.width}x{self.video.height} px; one feature has one frame size"
            )
        if self._rolls_over(num_frames):
            self._close_file()
            if self.file_index == self.chunks_size - 1:
                self.chunk_index, self.file_index = self.chunk_index + 1, 0
            else:
                self.file_index += 1
        if self._container is None:
            self._open()
        start = self._frames_in_file
        sampled = set(sample_indices(num_frames).tolist())
        hist = ChannelHistogram()
        times = np.arange(num_frames, dtype=np.float64) / self.fps + float(offset_s)
        d = self.video.definition
        time_base = Fraction(1, self.fps)
        try:
            for t, source_frame in enumerate(nearest_source_frames(source, times, where)):
                if t in sampled:
                    hist.add(source_frame.to_ndarray(format="rgb24"))
                # The decoded frame itself (reformat returns it unchanged when it is already in pix_fmt): no RGB
                # round trip. Re-sending it with a new pts is safe: the encoder takes its own reference at send.
                frame = source_frame.reformat(format=d.pix_fmt)
                frame.pts = start + t
                frame.time_base = time_base  # the encoder's; pts counts output frames
                frame.pict_type = av.video.frame.PictureType.NONE  # let gop place keyframes, not the source's
                for packet in self._stream.encode(frame):
                    self._container.mux(packet)
        except av.FFmpegError as exc:
            raise DatasetError(f"{where}: encoding {self.video.key} failed: {exc}") from None
        self._frames_in_file = start + num_frames
        return VideoEpisode(
            self.chunk_index,
            self.file_index,
            start / self.fps,
            (start + num_frames) / self.fps,
            hist.stats(self.quantiles, self.quantile_keys),
        )

    def _close_file(self) -> None:
        if self._container is None:
            return
        for packet in self._stream.encode(None):
            self._container.mux(packet)
        self._container.close()
        self._container = self._stream = None
        path = self.current_path
        self.files_written.append(path.relative_to(self.root).as_posix())
        if self.on_file is not None:
            self.on_file(path)

    def close(self) -> None:
        self._close_file()

    def abort(self) -> None:
        """Close the file without reporting it (after an error; the caller discards the directory)."""
        if self._container is not None:
            try:
                self._container.close()
            except Exception:  # an encoder in an error state: the directory is discarded anyway
                pass
            self._container = self._stream = None

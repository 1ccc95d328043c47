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

Statistics (lerobot 0.6.1 ``compute_episode_stats`` for ``video`` features): per channel over the pixels of sampled
frames (``sample_indices``: ``estimate_num_samples(T)`` frames evenly spread; frames larger than 300 px downsampled
by striding to about 150 px), divided by 255 (so in [0, 1]), shape (3, 1, 1); ``count`` = the number of sampled
frames. We accumulate a 256-bin histogram of the uint8 values per channel, which gives min, max, mean, std and the
quantiles exactly (numpy's linear interpolation) in constant memory.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from wbdata.dataset.errors import DatasetError
from wbdata.errors import SchemaError

VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
VIDEO_NAMES = ["height", "width", "channels"]
# lerobot 0.6.1 datasets/compute_stats.py constants of its image/video statistics (estimate_num_samples,
# auto_downsample_height_width): kept equal to lerobot's so our stats are the ones lerobot would compute.
LEROBOT_MIN_SAMPLES = 100
LEROBOT_MAX_SAMPLES = 10_000
LEROBOT_SAMPLES_POWER = 0.75
LEROBOT_DOWNSAMPLE_TARGET_PX = 150
LEROBOT_DOWNSAMPLE_ABOVE_PX = 300
#: A target time may lie this many source frame periods outside the decoded frames before it is an error.
MAX_GAP_SOURCE_FRAMES = 1.0

FileCallback = Callable[[Path], None]


# ------------------------------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class VideoDef:
    """One video feature of the spec.

    Attributes:
        key: feature key (``observation.images.head``); a LeRobot camera key.
        camera: the ``EpisodeInput.videos`` entry it is made from (``head``: the PICO headset camera).
        encoder: PyAV/FFmpeg encoder name (``libx264``).
        pix_fmt: encoded pixel format (``yuv420p``).
        gop: keyframe interval in frames (small = fast random access when decoding).
        crf: constant rate factor (quality; lower = better, larger files).
        preset: encoder speed preset.
        meaning: what the camera shows (info.json).
    """

    key: str
    camera: str
    encoder: str
    pix_fmt: str
    gop: int
    crf: int
    preset: str
    meaning: str

    def encoder_options(self) -> dict[str, str]:
        return {"crf": str(self.crf), "g": str(self.gop), "preset": self.preset}


def parse_video_defs(value: Any, source: str, feature_keys: set[str]) -> tuple[VideoDef, ...]:
    """The ``videos`` list of a feature spec (may be absent: no video features).

    Raises:
        SchemaError: naming the file and the bad key (``videos[<i>].<field>``).
    """
    if value is None:
        return ()
    if not isinstance(value, list):
        raise SchemaError(source, "videos", "expected a list of video features")
    fields = {"key", "camera", "encoder", "pix_fmt", "gop", "crf", "preset", "meaning"}
    out: list[VideoDef] = []
    for i, item in enumerate(value):
        where = f"videos[{i}]"
        if not isinstance(item, dict):
            raise SchemaError(source, where, "expected a mapping")
        missing = sorted(fields - item.keys())
        if missing:
            raise SchemaError(source, f"{where}.{missing[0]}", "missing")
        unknown = sorted(str(k) for k in item.keys() - fields)
        if unknown:
            raise SchemaError(source, f"{where}.{unknown[0]}", "unknown key")
        for name in ("key", "camera", "encoder", "pix_fmt", "preset", "meaning"):
            if not isinstance(item[name], str) or not item[name]:
                raise SchemaError(source, f"{where}.{name}", f"expected a non-empty string, found {item[name]!r}")
        for name in ("gop", "crf"):
            if isinstance(item[name], bool) or not isinstance(item[name], int) or item[name] < 0:
                raise SchemaError(source, f"{where}.{name}", f"expected a non-negative integer, found {item[name]!r}")
        if item["gop"] == 0:
            raise SchemaError(source, f"{where}.gop", "expected a positive keyframe interval")
        if not item["key"].startswith("observation.images."):
            raise SchemaError(
                source,
                f"{where}.key",
                f"a camera key starts with 'observation.images.' (LeRobot's camera convention), found {item['key']!r}",
            )
        if item["key"] in feature_keys or any(v.key == item["key"] for v in out):
            raise SchemaError(source, f"{where}.key", f"duplicate feature {item['key']!r}")
        if any(v.camera == item["camera"] for v in out):
            raise SchemaError(source, f"{where}.camera", f"camera {item['camera']!r} is used twice")
        try:
            import av

            av.codec.Codec(item["encoder"], "w")
        except Exception as exc:  # av.codec.codec.UnknownCodecError and friends
            raise SchemaError(source, f"{where}.encoder", f"not an FFmpeg encoder available to PyAV: {exc}") from None
        out.append(
            VideoDef(
                item["key"],
                item["camera"],
                item["encoder"],
                item["pix_fmt"],
                item["gop"],
                item["crf"],
                item["preset"],
                item["meaning"],
            )
        )
    return tuple(out)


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
        import av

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
    import av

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


# ------------------------------------------------------------------------------------------------- decoding
def nearest_source_frames(path: str | Path, times_s: np.ndarray, where: str) -> Iterator[Any]:
    """For each target time (s, video time since its first frame, increasing), the nearest source frame (an
    ``av.VideoFrame``; the same object again when it is the nearest to several targets), decoding the video once,
    front to back (at most two frames held).

    A tie between two frames goes to the later one. A target more than ``MAX_GAP_SOURCE_FRAMES`` source frame
    periods before the first or after the last frame is an error.

    Raises:
        DatasetError: unreadable video, or a target time the video does not cover (names ``where``, frame, times).
    """
    import av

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


# ------------------------------------------------------------------------------------------------- statistics
def estimate_num_samples(num_frames: int) -> int:
    """lerobot 0.6.1 ``estimate_num_samples``: frames sampled per episode for image statistics."""
    low = min(LEROBOT_MIN_SAMPLES, num_frames)
    return max(low, min(int(num_frames**LEROBOT_SAMPLES_POWER), LEROBOT_MAX_SAMPLES))


def sample_indices(num_frames: int) -> np.ndarray:
    """lerobot 0.6.1 ``sample_indices``: the sampled frame indices, evenly spread over the episode."""
    return np.unique(np.round(np.linspace(0, num_frames - 1, estimate_num_samples(num_frames))).astype(int))


def downsample(rgb: np.ndarray) -> np.ndarray:
    """lerobot 0.6.1 ``auto_downsample_height_width`` on an (H, W, 3) frame."""
    height, width = rgb.shape[:2]
    if max(width, height) < LEROBOT_DOWNSAMPLE_ABOVE_PX:
        return rgb
    factor = int(width / LEROBOT_DOWNSAMPLE_TARGET_PX) if width > height else int(height / LEROBOT_DOWNSAMPLE_TARGET_PX)
    return rgb[::factor, ::factor]


class ChannelHistogram:
    """Per-channel 256-bin histogram of uint8 RGB frames -> lerobot's video statistics (values / 255)."""

    def __init__(self) -> None:
        self.hist = np.zeros((3, 256), dtype=np.int64)
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        small = downsample(rgb)
        for c in range(3):
            self.hist[c] += np.bincount(small[..., c].ravel(), minlength=256)
        self.frames += 1

    def stats(self, quantiles: Sequence[float], quantile_keys: Sequence[str]) -> dict[str, np.ndarray]:
        """stat -> (3,) float64 in [0, 1] (``count`` -> (1,) int64 = sampled frames), as RunningStats folds them."""
        values = np.arange(256, dtype=np.float64)
        n = self.hist.sum(axis=1).astype(np.float64)
        mean = (self.hist * values).sum(axis=1) / n
        var = (self.hist * (values[None, :] - mean[:, None]) ** 2).sum(axis=1) / n
        nonzero = self.hist > 0
        out = {
            "min": nonzero.argmax(axis=1).astype(np.float64) / 255,
            "max": (255 - nonzero[:, ::-1].argmax(axis=1)).astype(np.float64) / 255,
            "mean": mean / 255,
            "std": np.sqrt(var) / 255,
            "count": np.array([self.frames], dtype=np.int64),
        }
        cum = np.cumsum(self.hist, axis=1)
        for q, key in zip(quantiles, quantile_keys):
            vals = np.empty(3)
            for c in range(3):
                pos = q * (n[c] - 1)  # numpy 'linear': sorted[floor] + frac * (sorted[ceil] - sorted[floor])
                lo, hi = int(np.floor(pos)), int(np.ceil(pos))
                v_lo = np.searchsorted(cum[c], lo, side="right")
                v_hi = np.searchsorted(cum[c], hi, side="right")
                vals[c] = v_lo + (pos - lo) * (v_hi - v_lo)
            out[key] = vals / 255
        return out


def image_stats_shape(stats: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """(3,) stats as lerobot stores image/video stats: (3, 1, 1); ``count`` stays (1,)."""
    return {k: v if k == "count" else np.asarray(v).reshape(-1, 1, 1) for k, v in stats.items()}


# ------------------------------------------------------------------------------------------------- writing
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
        import av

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
        import av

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

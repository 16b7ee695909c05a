"""MP4 recording of camera frames: H.264 (yuv420p) through the ffmpeg binary of imageio-ffmpeg, so
browsers (and the notebook's <video> tag) play the file."""

import base64
import os
import tempfile
from pathlib import Path

import numpy as np

from hw2lib import safe_io

ENCODER_PRESET = "veryfast"  # x264's: about 3x less encoding time than its default (medium), same quality setting


def check_video_path(path) -> Path:
    """`path` as a Path if it names an .mp4 (not a folder) in an existing, writable folder; else a
    clear SafeIOError (a ValueError).

    Called before a run, so a bad --video fails at once instead of after the simulation; folders are
    never created (a typo should not leave new folders behind).
    """
    return safe_io.check_output_path(path, "video", suffixes=(".mp4",))


class VideoWriter:
    """Streams RGB uint8 frames (H x W x 3, one size) to ffmpeg as they come: memory stays flat
    however long the recording. The MP4 is encoded into a temporary file beside `path` and renamed
    to `path` by `close()`, so `path` is always a whole, playable video (also after an interrupt,
    when `close()` runs in a `finally`). Use as a context manager or call `close()`."""

    def __init__(self, path, fps: float = 10.0):
        self.path = check_video_path(path)
        self.fps = float(fps)
        self.n_frames = 0
        self._writer = None
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.partial-", suffix=".mp4", dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)

    def write(self, frame) -> None:
        import imageio_ffmpeg

        frame = np.ascontiguousarray(frame, np.uint8)
        with safe_io.critical():  # a frame goes to ffmpeg whole or not at all
            if self._writer is None:
                h, w = frame.shape[:2]
                self.size = (w, h)
                self._writer = imageio_ffmpeg.write_frames(
                    str(self._tmp), (w, h), fps=self.fps, codec="libx264", pix_fmt_out="yuv420p",
                    macro_block_size=2, quality=7, ffmpeg_log_level="error",
                    output_params=["-preset", ENCODER_PRESET])
                self._writer.send(None)
            elif frame.shape[1::-1] != self.size:
                raise ValueError(f"{self.path}: frame {self.n_frames} is {frame.shape[1]}x{frame.shape[0]}, "
                                 f"the video is {self.size[0]}x{self.size[1]}")
            self._writer.send(frame)
            self.n_frames += 1

    def close(self) -> Path | None:
        """Finish the MP4 and move it to `path`; returns `path`, or None when no frame was written."""
        with safe_io.critical():
            if self._writer is not None:
                self._writer.close()
                self._writer = None
                if self.n_frames:
                    os.chmod(self._tmp, 0o644)
                    os.replace(self._tmp, self.path)
            self._tmp.unlink(missing_ok=True)
        return self.path if self.n_frames else None

    def abort(self) -> None:
        """Stop without keeping anything: the temporary file is deleted and `path` (an older video there
        included) is left as it was. For a run that failed; an interrupted run `close()`s instead."""
        with safe_io.critical():
            if self._writer is not None:
                try:
                    self._writer.close()
                except Exception:  # noqa: BLE001 - the encoder of a failed run: nothing of it is kept
                    pass
                self._writer = None
            self._tmp.unlink(missing_ok=True)
            self.n_frames = 0

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None or issubclass(exc_type, KeyboardInterrupt):
            self.close()  # done, or interrupted: the frames so far are a whole video
        else:
            self.abort()


def write_mp4(path, frames, fps: float = 10.0) -> Path:
    """Write RGB uint8 frames (each H x W x 3, same size) to an H.264 MP4; returns the path."""
    writer = VideoWriter(path, fps)
    with writer:
        for frame in frames:
            writer.write(frame)
    if not writer.n_frames:
        raise ValueError(f"{path}: no frames to write")
    return writer.path


def mp4_html(path, width: int = 300) -> str:
    """An HTML <video> element with the MP4 embedded as base64 (for IPython.display.HTML)."""
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return (f'<video width="{width}" controls loop autoplay muted>'
            f'<source src="data:video/mp4;base64,{data}" type="video/mp4"></video>')

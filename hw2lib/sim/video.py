"""MP4 recording of camera frames: H.264 (yuv420p) through the ffmpeg binary of imageio-ffmpeg, so
browsers (and the notebook's <video> tag) play the file."""

import base64
import os
from pathlib import Path

import numpy as np


def check_video_path(path) -> Path:
    """`path` as a Path if it names an .mp4 in an existing, writable folder; else a clear ValueError.

    Called before a run, so a bad --video fails at once instead of after the simulation; folders are
    never created (a typo should not leave new folders behind).
    """
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"{path}: expected a file name ending in .mp4")
    parent = path.expanduser().resolve().parent
    if not parent.is_dir():
        raise ValueError(f"{path}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{path}: folder {parent} is not writable")
    return path


def write_mp4(path, frames, fps: float = 10.0) -> Path:
    """Write RGB uint8 frames (each H x W x 3, same size) to an H.264 MP4; returns the path."""
    import imageio_ffmpeg

    frames = list(frames)
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    path = check_video_path(path)
    h, w = frames[0].shape[:2]
    writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                         macro_block_size=2, quality=7, ffmpeg_log_level="error")
    writer.send(None)
    for frame in frames:
        writer.send(np.ascontiguousarray(frame, np.uint8))
    writer.close()
    return path


def mp4_html(path, width: int = 300) -> str:
    """An HTML <video> element with the MP4 embedded as base64 (for IPython.display.HTML)."""
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return (f'<video width="{width}" controls loop autoplay muted>'
            f'<source src="data:video/mp4;base64,{data}" type="video/mp4"></video>')

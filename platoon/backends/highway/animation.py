"""The run's animation files from highway-env's frames: a GIF through Pillow, an MP4 where ffmpeg is found."""

from __future__ import annotations

import io
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image


def gif(frames: list[np.ndarray], fps: float) -> bytes:
    """An endlessly looping GIF of (H, W, 3) uint8 ``frames`` at ``fps`` [1/s] (GIF keeps 10 ms steps)."""
    images = [Image.fromarray(f) for f in frames]
    out = io.BytesIO()
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0)
    return out.getvalue()


def mp4(frames: list[np.ndarray], fps: float) -> bytes | None:
    """An H.264 MP4 of ``frames`` at ``fps`` [1/s] through the ``ffmpeg`` executable; None where there is none
    or it fails (the GIF is the animation every run has)."""
    exe = shutil.which("ffmpeg")
    if exe is None:
        return None
    h, w, _ = frames[0].shape
    with tempfile.TemporaryDirectory(prefix="platoon-mp4-") as tmp:
        target = Path(tmp) / "animation.mp4"
        # yuv420p (what players read) needs even sides: pad by a pixel where one is odd.
        command = [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}"]
        command += ["-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"]
        done = subprocess.run([*command, str(target)], input=b"".join(f.tobytes() for f in frames), check=False)
        return target.read_bytes() if done.returncode == 0 and target.is_file() else None

"""``bt-blind run ... --record FILE.mp4|FILE.gif``: a headless video of a simulated run.

:class:`VideoRecorder` is a runner observer. At every frame time of rig clock
(``fps`` frames per rig second) it asks the rig for a picture (PyBullet's
software renderer, no display needed), writes the rig time and the running
behaviour's path as a caption, and appends the frame. MP4 goes through the
ffmpeg that ``imageio-ffmpeg`` ships (the ``video`` extra); GIF through Pillow.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

from bt_blind.errors import UsageError
from bt_blind.rigs import RigKind
from bt_blind.viz.panels import cut_key

__all__ = ["VideoRecorder", "FORMATS", "check_record_args"]

#: File endings and what writes them.
FORMATS = {".mp4": "ffmpeg", ".gif": "pillow"}
#: Frame size in pixels (width, height): a 4:3 picture that keeps the cell readable;
#: a GIF is kept in memory until the end, so its frames are smaller.
FRAME_SIZE = {".mp4": (480, 360), ".gif": (320, 240)}


def check_record_args(path: str, fps: float, rig: str) -> None:
    """Refuse, before the run starts, what cannot be recorded (UsageError, exit 2)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise UsageError(f"--record {path}: the file must end in .mp4 or .gif")
    if not fps > 0 or fps > 60:
        raise UsageError(f"--fps must be in (0, 60] frames per rig second (got {fps:g})")
    if rig == RigKind.REAL:
        raise UsageError("--record needs a simulated rig (--rig sim, or --rig real --dry-run)")
    if rig == RigKind.NULL:
        raise UsageError("--record needs a simulated rig (the null rig has nothing to show)")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise UsageError(
            "--record .mp4 needs ffmpeg: pip install 'bt-blind[video]' (or record a .gif)"
        )
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise UsageError(f"--record {path}: no such folder {parent}")


class VideoRecorder:
    """A runner observer that renders the simulated cell at ``fps`` frames per rig second."""

    def __init__(self, path: str | Path, fps: float = 10.0, size: tuple[int, int] | None = None):
        """Record to ``path`` (.mp4 or .gif) at ``fps`` frames per rig second."""
        self.path = Path(path)
        self.fps = float(fps)
        self.size = size or FRAME_SIZE[self.path.suffix.lower()]
        self.frames = 0
        self._next_t = 0.0
        self._gif: list[Any] = []
        self._mp4: Any = None
        self._last: Any = None
        self._t0 = 0.0

    # ------------------------------------------------------------------ runner hooks

    def on_setup(self, runner: Any) -> None:
        """Check the rig can render, open the writer, take the first frame."""
        if not callable(getattr(runner.rig, "render", None)):
            raise UsageError("--record needs a simulated rig (this rig cannot render)")
        self._t0 = float(runner.rig.clock.now())
        if self.path.suffix.lower() == ".mp4":
            import imageio_ffmpeg

            self._mp4 = imageio_ffmpeg.write_frames(
                str(self.path),
                self.size,
                fps=self.fps,
                quality=7,
                macro_block_size=8,
                ffmpeg_log_level="error",
            )
            self._mp4.send(None)
        self._frame(runner)

    def on_tick(self, runner: Any) -> None:
        """Take every frame whose time has come; when ticks are further apart than frames,
        the picture is repeated, so the video still plays in rig time."""
        t = float(runner.rig.clock.now()) - self._t0
        if t + 1e-9 < self._next_t:
            return
        self._frame(runner)
        while t + 1e-9 >= self._next_t:
            self._repeat()

    def on_event(self, runner: Any, event: Any) -> None:
        """Events are not drawn (the caption names the running node)."""

    def on_finish(self, runner: Any, result: Any) -> None:
        """The last frame, with the result in the caption, then close the file."""
        status = getattr(result, "status", "")
        self._frame(runner, f"{status}" if status else None)
        self.close()

    # ------------------------------------------------------------------ frames

    def _running(self, runner: Any) -> str:
        tip = runner.tree.root.tip() if getattr(runner, "tree", None) is not None else None
        if tip is None:
            return ""
        names = []
        node = tip
        while node is not None:
            names.append(node.name)
            node = node.parent
        return "/".join(reversed(names[:-1])) or tip.name

    def _frame(self, runner: Any, note: str | None = None) -> None:
        from PIL import Image, ImageDraw

        t = float(runner.rig.clock.now()) - self._t0
        rgb = runner.rig.render(*self.size)
        img = Image.fromarray(rgb)
        draw = ImageDraw.Draw(img)
        width = max(10, self.size[0] // 6 - 16)  # characters of the default font that fit
        where = note or cut_key(self._running(runner), width).replace("…", "...")
        draw.rectangle((0, 0, self.size[0], 16), fill=(20, 20, 20))
        draw.text((4, 2), f"t = {t:7.2f} s   {where}", fill=(255, 255, 255))
        if self._mp4 is not None:
            self._last = img.tobytes()
        else:
            self._last = img.convert("P", palette=Image.Palette.ADAPTIVE, colors=128)
        self._repeat()

    def _repeat(self) -> None:
        """Write the last picture as the next frame."""
        if self._mp4 is not None:
            self._mp4.send(self._last)
        else:
            self._gif.append(self._last)
        self.frames += 1
        self._next_t = self.frames / self.fps

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
        if self._gif:
            first, rest = self._gif[0], self._gif[1:]
            first.save(
                self.path,
                save_all=True,
                append_images=rest,
                duration=round(1000.0 / self.fps),
                loop=0,
                optimize=False,
            )
            self._gif = []

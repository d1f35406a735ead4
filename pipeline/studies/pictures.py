"""Pictures of the paper's simulations, taken in the real Rerun viewer from their recordings.

Usage::

    python -m pipeline.studies.pictures [--out docs/images] [--recordings DIR] [NAME ...]

For each picture (Simulation 1 left and right, Simulation 2 with gamma = 7, 4
and 3, the 3D vine on a branch, the stem past a step-shaped wall) the
experiment's config is composed from ``conf/`` with Hydra's compose API, the
solver is run directly at ds = 0.01 to the experiment's final time into a
:class:`~pipeline.recording.recording.RunRecording`, and the viewer
renders the recording headless with a software Vulkan driver, listening on
127.0.0.1 only, and saves the screenshot once the recording has loaded and the
viewer's start-up notice is gone (:func:`render`).

The driver is Debian's ``mesa-vulkan-drivers`` (lavapipe); without it the
command stops with a hint saying how to install it.
"""
from __future__ import annotations

import argparse
import glob
import os
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np
from matplotlib.image import imread
from omegaconf import OmegaConf

from stemsolver import ConfigError, Simulation

from ..recording import viewer

from ..config.build import build
from ..recording.recording import RunRecording
from ..recording.blueprint import STEM_COLOR
from .reference import compose_config

ROOT = Path(__file__).resolve().parents[2]
IMAGES = ROOT / "docs" / "images"
WINDOW = "1280x800"
SCREENSHOT_TIMEOUT = 120.0
#: A picture shows the final state: level ``series`` keeps the recording small enough for the
#: headless viewer to load it before it takes the screenshot.
PICTURE_LEVEL = "series"
VULKAN_ICDS = "/usr/share/vulkan/icd.d/lvp_icd*.json"
ATTEMPTS = 3
#: A picture shows the stem when at least this many pixels have its colour (a 1280x800 window is
#: saved as 2560x1600 pixels; a frame without the stem has none).
MIN_STEM_PIXELS = 500
COLOR_TOLERANCE = 60
#: The background of the viewer's notification toasts (Rerun 0.41, dark theme), drawn at the top right.
NOTICE_COLOR = (33, 33, 33)
#: A toast covers about 20000 pixels of that colour in the top-right corner (the top fifth of the
#: window, its right third); a picture without one has a few dozen there.
MIN_NOTICE_PIXELS = 2000
DRIVER_HINT = ("no software Vulkan driver (lavapipe) found; install it with "
               "`apt-get update && apt-get install -y mesa-vulkan-drivers`")


@dataclass(frozen=True)
class Picture:
    """One picture: an experiment of ``conf/experiment/``, its resolution and the parameters of the paper's case."""

    name: str
    experiment: str
    overrides: tuple[str, ...]


PICTURES = (
    Picture("simulation1_left", "simulation1_left", ("solver.ds=0.01",)),
    Picture("simulation1_right", "simulation1_right", ("solver.ds=0.01",)),
    Picture("simulation2_gamma7", "two_obstacles", ("solver.ds=0.01", "model.gamma=7")),
    Picture("simulation2_gamma4", "two_obstacles", ("solver.ds=0.01", "model.gamma=4")),
    Picture("simulation2_gamma3", "two_obstacles", ("solver.ds=0.01", "model.gamma=3")),
    Picture("vine_branch_3d", "vine_branch_3d", ("solver.ds=0.01",)),
    Picture("step_wall", "step_wall", ("solver.ds=0.01",)),
)


class PictureError(Exception):
    """The viewer could not take a picture: the message is one line saying why."""


def vulkan_driver() -> str | None:
    """The installed lavapipe ICD file, or None when the software Vulkan driver is missing."""
    found = sorted(glob.glob(VULKAN_ICDS))
    return found[0] if found else None


def rerun_command() -> str:
    """The ``rerun`` CLI of this environment (:func:`pipeline.recording.viewer.rerun_command`)."""
    try:
        return viewer.rerun_command()
    except ConfigError as error:
        raise PictureError(str(error)) from None


def stem_pixels(png: Path) -> int:
    """How many pixels of the picture have the stem's colour (within ``COLOR_TOLERANCE``, L1 in 0-255)."""
    rgb = np.rint(imread(png)[..., :3] * 255)
    return int(np.count_nonzero(np.abs(rgb - np.array(STEM_COLOR)).sum(axis=-1) < COLOR_TOLERANCE))


def notice_pixels(png: Path) -> int:
    """How many pixels of the picture's top-right corner have the background colour of a notification toast."""
    rgb = np.rint(imread(png)[..., :3] * 255)
    height, width = rgb.shape[:2]
    corner = rgb[: height // 5, 2 * width // 3:]
    return int(np.count_nonzero(np.all(corner == np.array(NOTICE_COLOR), axis=-1)))


def render(recording: Path, png: Path, *, window: str = WINDOW, timeout: float = SCREENSHOT_TIMEOUT) -> Path:
    """One run of the headless viewer: open ``recording`` and save the window as ``png`` once it has
    loaded, with no notification drawn over the plots.

    The viewer listens on 127.0.0.1 at a free port and is driven through Rerun's
    ``ViewerClient``: the screenshot is taken when the viewer reports nothing left
    to load, not after a fixed wait.  That gRPC server is what the client talks
    to, and the viewer announces it ("Listening for gRPC connections") in a toast
    over the top-right plots for its first 4 s.  ``RUST_LOG=error`` keeps the other
    start-up notices (graphics backend, software rasterizer) off the picture, but
    not that one, and Rerun 0.41 has no option, flag or variable that turns it off;
    so the screenshot is taken again, half a second later, while the toast is on
    it (:func:`notice_pixels`).
    """
    from rerun.experimental import ViewerClient

    if vulkan_driver() is None:
        raise PictureError(DRIVER_HINT)
    png.unlink(missing_ok=True)
    port = viewer.free_port()
    command = [rerun_command(), "--headless", "--renderer", "vulkan", "--bind", viewer.HOST, "--port", str(port),
               "--window-size", window, "--hide-welcome-screen"]
    try:
        with _environment(CI="1", RUST_LOG="error"):
            process = viewer.start(command, (port,), what="headless viewer", timeout=timeout)
    except ConfigError as error:
        raise PictureError(f"the viewer failed on {recording}: {error}") from None
    try:
        client = ViewerClient(viewer.grpc_url(port))
        client.open(str(Path(recording).resolve()))
        deadline = time.monotonic() + timeout
        while True:
            state = client.get_state()
            if not state.loading and state.recordings:
                break
            if time.monotonic() > deadline:
                raise PictureError(f"the viewer took more than {timeout:.0f} s to load {recording}")
            time.sleep(0.1)
        while True:
            client.save_screenshot(str(Path(png).resolve()))
            if notice_pixels(png) < MIN_NOTICE_PIXELS:
                break
            if time.monotonic() > deadline:
                raise PictureError(f"the viewer's start-up notice stayed over the plots for more than {timeout:.0f} s")
            time.sleep(0.5)
    finally:
        viewer.stop(process)
    if not png.is_file():
        raise PictureError(f"the viewer saved no picture of {recording}")
    return png


@contextmanager
def _environment(**variables):
    """Set environment variables for the processes started inside."""
    saved = {name: os.environ.get(name) for name in variables}
    os.environ.update(variables)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def screenshot(recording: Path, png: Path, *, attempts: int = ATTEMPTS, **options) -> Path:
    """Render ``recording`` until the picture shows the stem.

    A picture without the stem's colour (a frame drawn before the first paint
    on a busy machine) is taken again.
    """
    for _ in range(attempts):
        if stem_pixels(render(recording, png, **options)) >= MIN_STEM_PIXELS:
            return png
    raise PictureError(f"the viewer did not draw the stem of {recording} in {attempts} attempts "
                       "(it shoots before the data has loaded: retry on a less busy machine)")


def record(picture: Picture, path: Path) -> str:
    """Run the picture's experiment straight through the solver into a recording; returns its status."""
    cfg = compose_config([f"+experiment={picture.experiment}", *picture.overrides], path.parent)
    scene, model, options = build(cfg)
    sim = Simulation(scene, model, options)
    config = OmegaConf.to_container(cfg, resolve=True)
    config["experiment"] = picture.name
    recording = RunRecording(path, scene=scene, effects=tuple(sorted(sim.effects)), config=config,
                             version=version("stemgrowth"), level=PICTURE_LEVEL, bare=True)
    for steps in sim.blocks():
        recording.on_block(steps)
    recording.on_close(sim.summary)
    return sim.summary.status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.studies.pictures", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"pictures to make (default: all of {', '.join(p.name for p in PICTURES)})")
    parser.add_argument("--out", type=Path, default=IMAGES, help="where the PNGs go (default: docs/images)")
    parser.add_argument("--recordings", type=Path, default=None,
                        help="keep the recordings in this directory (default: a temporary one)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - {p.name for p in PICTURES})
    if unknown:
        parser.error(f"unknown pictures {unknown}; choose from {', '.join(p.name for p in PICTURES)}")
    if vulkan_driver() is None:
        print(f"pictures: {DRIVER_HINT}", file=sys.stderr)
        return 2
    chosen = [p for p in PICTURES if not args.names or p.name in args.names]
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.recordings or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for picture in chosen:
            rrd = folder / f"{picture.name}.rrd"
            status = record(picture, rrd)
            try:
                png = screenshot(rrd, args.out / f"{picture.name}.png")
            except PictureError as error:
                print(f"pictures: {error}", file=sys.stderr)
                return 1
            print(f"{picture.name}: run {status}, picture {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

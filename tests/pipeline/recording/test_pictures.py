"""The headless Rerun viewer renders a recording, and the picture shows the stem."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.studies import pictures
from pipeline.recording.recording import RunRecording

from tests.pipeline.recording.recording_runs import TWO_DISCS

needs_vulkan = pytest.mark.skipif(
    pictures.vulkan_driver() is None,
    reason="no software Vulkan driver: apt-get install -y mesa-vulkan-drivers")


@needs_vulkan
def test_picture_shows_the_stem_and_a_blank_frame_does_not(contact_rrd, contact_run, tmp_path):
    blank = RunRecording(tmp_path / "blank.rrd", scene=TWO_DISCS, effects=contact_run.summary.effects,
                         config={}, version="0.1.0")
    blank.on_close(contact_run.summary)  # the obstacles and no step: the same views without a stem
    frame = pictures.render(tmp_path / "blank.rrd", tmp_path / "blank.png")
    assert pictures.stem_pixels(frame) == 0
    picture = pictures.screenshot(contact_rrd, tmp_path / "stem.png")
    assert pictures.stem_pixels(picture) >= pictures.MIN_STEM_PIXELS
    assert pictures.notice_pixels(picture) < pictures.MIN_NOTICE_PIXELS  # the start-up toast is gone


def test_a_notification_toast_in_the_top_right_corner_is_seen(tmp_path):
    from matplotlib.image import imsave

    frame = np.full((800, 1280, 3), 13, dtype=np.uint8)  # the viewer's dark background
    imsave(tmp_path / "clean.png", frame)
    frame[36:112, 945:1272] = pictures.NOTICE_COLOR  # where the viewer draws its toasts
    imsave(tmp_path / "toast.png", frame)
    assert pictures.notice_pixels(tmp_path / "clean.png") == 0
    assert pictures.notice_pixels(tmp_path / "toast.png") >= pictures.MIN_NOTICE_PIXELS


def test_missing_driver_gives_the_install_hint(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(pictures, "VULKAN_ICDS", str(tmp_path / "none" / "*.json"))
    assert pictures.main(["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "apt-get install -y mesa-vulkan-drivers" in err
    with pytest.raises(pictures.PictureError, match="mesa-vulkan-drivers"):
        pictures.screenshot(tmp_path / "any.rrd", tmp_path / "any.png")


def test_unknown_picture_is_refused(capsys):
    with pytest.raises(SystemExit) as stop:
        pictures.main(["simulation9"])
    assert stop.value.code == 2 and "simulation1_left" in capsys.readouterr().err


@needs_vulkan
def test_the_picture_viewer_listens_on_localhost_only(contact_rrd, tmp_path, monkeypatch):
    import psutil

    from pipeline.recording import viewer

    seen, stop = [], viewer.stop

    def stop_after_looking(process):
        root = psutil.Process(process.pid)  # the `rerun` wrapper and the viewer binary it starts
        seen.append({c.laddr.ip for proc in (root, *root.children(recursive=True))
                     for c in proc.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN})
        stop(process)

    monkeypatch.setattr(viewer, "stop", stop_after_looking)
    pictures.render(contact_rrd, tmp_path / "stem.png")
    assert seen == [{"127.0.0.1"}]

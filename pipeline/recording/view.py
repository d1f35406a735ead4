"""Open a finished run in Rerun's viewer: ``python -m pipeline.recording.view RUN [--web]``.

``RUN`` is a run folder (its ``recording.rrd``) or a recording file.  Without
``--web`` the native viewer opens it (it needs a display); with ``--web`` Rerun's
web viewer serves it on 127.0.0.1 and the command prints the URL to open in a
browser (from another machine, through an ssh tunnel of both ports), until
Ctrl-C.  The recording is read and checked first (:func:`pipeline.recording.replay.read`):
a missing or damaged one stops with one line and exit status 2, and so does a
taken port or a missing display.

The viewer runs in a process group of its own and dies with this command: on
Ctrl-C, SIGTERM or SIGHUP the whole group is stopped, and on Linux the viewer
is also told to end when this command's process ends (``PR_SET_PDEATHSIG``),
and this command when its parent does, so that no viewer is left holding the ports.
"""
from __future__ import annotations

import argparse
import ctypes
import signal
import sys
from pathlib import Path

from stemsolver import ConfigError

from . import viewer
from .replay import RecordingError, quiet_stderr, read

#: prctl's option that sends a signal to a process when its parent ends (Linux).
PR_SET_PDEATHSIG = 1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def recording_path(run: Path) -> Path:
    """The recording of ``run``: the file itself, or a run folder's ``recording.rrd``."""
    return run / "recording.rrd" if run.is_dir() else run


def end_with_parent(signum: int) -> None:
    """Ask the kernel to send ``signum`` to this process when its parent ends (Linux only; elsewhere nothing)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signum))


class Stop(Exception):
    """A stop signal reached the command."""


def _stop(signum, frame):
    raise Stop(signal.Signals(signum).name)


def serve(command: list[str], ports: tuple[int, ...], what: str) -> int:
    """Run the viewer ``command`` until it ends or a stop signal comes; then stop its process group."""
    previous = {s: signal.signal(s, _stop) for s in STOP_SIGNALS}
    process = None
    try:
        process = viewer.start(command, ports, what=what, preexec_fn=lambda: end_with_parent(signal.SIGKILL))
        if ports[1:]:
            print(f"viewing {command[-1]} at {viewer.web_url(ports[1], ports[0])} until Ctrl-C", flush=True)
        return 0 if process.wait() == 0 else 1
    except Stop:
        return 0
    finally:
        if process is not None:
            viewer.stop(process)
        for s, h in previous.items():
            signal.signal(s, h)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.recording.view",
                                     description="Open a run's recording in the Rerun viewer: the native one, "
                                                 "or with --web the web viewer on 127.0.0.1.",
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("run", type=Path, help="a run folder or its recording.rrd")
    parser.add_argument("--web", action="store_true", help="serve the web viewer and print its URL")
    parser.add_argument("--port", type=int, default=0, help="the viewer's gRPC port (0: a free one)")
    parser.add_argument("--web-port", type=int, default=0, help="the web viewer's HTTP port (0: a free one)")
    args = parser.parse_args(argv)
    end_with_parent(signal.SIGTERM)
    path = recording_path(args.run)
    try:
        with quiet_stderr():
            read(path)
        port = viewer.check_port("--port", args.port)
        if args.web:
            web_port = viewer.check_port("--web-port", args.web_port)
            command = [viewer.rerun_binary(), "--serve-web", "--bind", viewer.HOST, "--port", str(port),
                       "--web-viewer-port", str(web_port), str(path.resolve())]
            return serve(command, (port, web_port), "web viewer server")
        viewer.check_display("DISPLAY", "--web")
        command = [viewer.rerun_binary(), "--bind", viewer.HOST, "--port", str(port), str(path.resolve())]
        return serve(command, (port,), "viewer")
    except RecordingError as error:
        print(f"view: {error}", file=sys.stderr)
        return 2
    except ConfigError as error:
        print(f"view: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

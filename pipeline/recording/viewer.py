"""Rerun viewers the pipeline starts or connects to, for watching a run live.

``recording.live`` chooses one, the way Rerun's own examples offer them:

``spawn``
    a native viewer (``rerun``) started for the run, which stays open after it;
``serve``
    Rerun's web viewer and its gRPC server (``rerun --serve-web``): the run prints
    the URL to open in a browser and, once it has ended and written its outputs,
    keeps serving until Ctrl-C;
``connect``
    a viewer that is already running, at ``recording.url``
    (``rerun+http://HOST:PORT/proxy``).

Every viewer or server started here binds 127.0.0.1 (Rerun's default is
0.0.0.0: every interface), so only this machine can reach it; from another
machine, watch through an ssh tunnel.  A viewer that cannot be started or
reached is a :class:`~stemsolver.ConfigError` raised before the run starts.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote, urlsplit

from stemsolver import ConfigError

from ..config.ports import HOST, free_port, listening

LIVE = ("spawn", "serve", "connect")
#: How long a started viewer may take to listen on its port.
START_TIMEOUT = 30.0
#: How long to try to reach a viewer at ``recording.url``.
CONNECT_TIMEOUT = 3.0


def rerun_command() -> str:
    """The ``rerun`` CLI of this environment (next to the interpreter), else the one on PATH."""
    beside = Path(sys.executable).parent / "rerun"
    found = str(beside) if beside.exists() else shutil.which("rerun")
    if found is None:
        raise ConfigError("recording.live", "the `rerun` command is not installed", "install rerun-sdk")
    return found


def rerun_binary() -> str:
    """The viewer binary that the ``rerun`` command runs (package ``rerun_cli``), else the ``rerun`` command.

    Started directly, the binary is the one process to stop, and it can be told to end with its parent.
    """
    try:
        import rerun_cli
    except ImportError:
        return rerun_command()
    binary = Path(rerun_cli.__file__).parent / "rerun"
    return str(binary) if binary.exists() else rerun_command()


def grpc_url(port: int, host: str = HOST) -> str:
    """The ``rerun+http://HOST:PORT/proxy`` URL of a viewer's gRPC server."""
    return f"rerun+http://{host}:{port}/proxy"


def web_url(web_port: int, port: int) -> str:
    """The address of the served web viewer, opening the stream of the gRPC server on ``port``."""
    return f"http://{HOST}:{web_port}/?url={quote(grpc_url(port), safe='')}"


def check_port(field: str, port: int) -> int:
    """``port`` (0: a free one) on 127.0.0.1, refused as ``field`` when something listens there."""
    port = port or free_port()
    if listening(HOST, port):
        raise ConfigError(field, f"port {port} on {HOST} is in use", f"pick another {field}, or 0 for a free one")
    return port


def check_display(field: str, alternative: str) -> None:
    """Refuse a native viewer (asked for by ``field``) on Linux without a display, pointing to ``alternative``."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(field, "a native viewer needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set)",
                          f"use {alternative} and open its URL (through an ssh tunnel from another machine)")


def start(command: list[str], ports: tuple[int, ...], *, what: str, timeout: float = START_TIMEOUT,
          preexec_fn=None) -> subprocess.Popen:
    """Start a viewer process in its own session (process group) and wait until it listens on 127.0.0.1
    at ``ports``; ``preexec_fn`` runs in the child before the viewer."""
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=preexec_fn,
                               env={**os.environ, "RERUN_APP_ONLY": "true"})
    deadline = time.monotonic() + timeout
    while not all(listening(HOST, port) for port in ports):
        if process.poll() is not None:
            last = next((line for line in reversed(process.stderr.read().splitlines()) if line.strip()), "no output")
            raise ConfigError("recording.live", f"the {what} exited (status {process.returncode}): {last.strip()}",
                              "pick another recording.live, or recording.live=null")
        if time.monotonic() > deadline:
            stop(process)
            raise ConfigError("recording.live", f"the {what} did not listen on {HOST} port {', '.join(map(str, ports))} "
                              f"within {timeout:.0f} s",
                              "retry, or pick another recording.port")
        time.sleep(0.1)
    return process


def stop(process: subprocess.Popen) -> None:
    """End a viewer process started by :func:`start`, with everything it started."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


@dataclass
class LiveViewer:
    """A viewer that receives a run's stream at ``url``; ``web`` is the page of a served web viewer."""

    mode: str
    url: str
    process: subprocess.Popen | None = None
    web: str | None = None

    def linger(self) -> None:
        """A served viewer keeps serving until Ctrl-C, then stops; the others return at once
        (a spawned viewer stays open on its own)."""
        if self.mode != "serve":
            return
        print(f"serving the recording at {self.web} until Ctrl-C", flush=True)
        try:
            self.process.wait()
        except KeyboardInterrupt:
            pass
        finally:
            stop(self.process)


def open_live(live: str | None, *, url: str | None = None, port: int = 0, web_port: int = 0) -> LiveViewer | None:
    """Start or reach the viewer ``recording.live`` asks for (None: no live viewer).

    ``port`` is the gRPC port of a started viewer and ``web_port`` the HTTP port of
    the served web viewer; 0 picks a free port.
    """
    if live is None:
        return None
    if live not in LIVE:
        raise ConfigError("recording.live", f"unknown value {live!r}", f"choose one of {', '.join(LIVE)}, or null")
    if live == "connect":
        if not url:
            raise ConfigError("recording.url", "recording.live=connect needs the viewer's URL",
                              f"set recording.url={grpc_url(9876)}")
        parts = urlsplit(url)
        if parts.scheme not in ("rerun", "rerun+http", "rerun+https") or not parts.hostname or parts.path != "/proxy":
            raise ConfigError("recording.url", f"{url!r} is not a viewer URL", f"write it as {grpc_url(9876)}")
        default = 443 if parts.scheme == "rerun+https" else 80
        if not listening(parts.hostname, parts.port or default, CONNECT_TIMEOUT):
            raise ConfigError("recording.url", f"no viewer listening at {url}",
                              "start one (`rerun --bind 127.0.0.1`) or use recording.live=spawn")
        return LiveViewer("connect", url)
    port = check_port("recording.port", port)
    web_port = check_port("recording.web_port", web_port) if live == "serve" else 0
    if live == "spawn":
        check_display("recording.live", "recording.live=serve")
        command = [rerun_binary(), "--bind", HOST, "--port", str(port), "--expect-data-soon"]
        return LiveViewer("spawn", grpc_url(port), start(command, (port,), what="viewer"))
    command = [rerun_binary(), "--serve-web", "--bind", HOST, "--port", str(port), "--web-viewer-port", str(web_port)]
    viewer = LiveViewer("serve", grpc_url(port), start(command, (port, web_port), what="web viewer server"), web_url(web_port, port))
    print(f"watch the run at {viewer.web}", flush=True)
    return viewer

"""Imported first by hfsim's fork server (:data:`hfsim.campaign.executors.PRELOAD`): the server
ignores SIGINT from here on.

Python's fork server ignores SIGINT only after importing its preload modules (numpy, JSBSim,
the flight: about a second), so a Ctrl-C to the process group in that second printed the
server's KeyboardInterrupt traceback under hfsim's one-line message. The parent handles
Ctrl-C; the workers forked from the server ignore it too (``_worker_main``). Imported anywhere
else, this module does nothing: it acts only inside the fork server's ``main``.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["in_fork_server"]


def in_fork_server() -> bool:
    """Whether this import runs inside :func:`multiprocessing.forkserver.main`."""
    frame = sys._getframe()
    suffix = os.path.join("multiprocessing", "forkserver.py")
    while frame is not None:
        if frame.f_code.co_name == "main" and frame.f_code.co_filename.endswith(suffix):
            return True
        frame = frame.f_back
    return False


if in_fork_server():
    signal.signal(signal.SIGINT, signal.SIG_IGN)

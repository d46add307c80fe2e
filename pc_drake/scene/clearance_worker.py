"""A clearance worker process: ``python -m pc_drake.scene.clearance_worker SCENE_FILE NAME``.

Loads the scene once, then answers ``(configurations, influence)`` requests on stdin with the
``(environment, self)`` clearance arrays on stdout (``pc_drake.scene.clearance`` starts and feeds
it); an error is answered as a string and the worker keeps serving.
"""

from __future__ import annotations

import logging
import sys

from pc_drake.scene.clearance import receive, send
from pc_drake.scene.config import load_scene_config
from pc_drake.scene.scene import Scene


def serve(path: str, name: str) -> None:
    scene = Scene(load_scene_config(path, name))
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    while True:
        try:
            q, influence = receive(stdin)
        except EOFError:
            return
        try:
            send(stdout, scene._clearance_serial(q, influence))
        except Exception as exc:  # report, keep serving
            send(stdout, f"{type(exc).__name__}: {exc}")


if __name__ == "__main__":
    logging.getLogger("drake").setLevel(logging.WARNING)
    serve(sys.argv[1], sys.argv[2])

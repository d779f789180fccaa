"""The live viewer of ``--meshcat``: Drake's Meshcat on loopback, its URL printed.

Drake serves every Meshcat it makes, also the one that only records an HTML
replay (``--html``, the replays of ``rwalk tune``): it has no Meshcat that
records without a server. Each says so in a log line ("Meshcat listening for
connections at ..."); ``rwalk`` drops that line (:func:`quiet_meshcat_servers`)
and prints the address of the viewer it serves for ``--meshcat`` itself.
"""

from __future__ import annotations

import argparse
import logging
import sys

from rwalk_drake.common.runtime import DRAKE_LOGGER
from rwalk_drake.sim.replay import DropMeshcatListening

MESHCAT_HELP = (
    "serve Drake's Meshcat on localhost (port 7000 or the next free one, URL printed) "
    "and draw the simulation live; afterwards it replays the run"
)


def live_meshcat(args: argparse.Namespace):
    """With ``--meshcat``: a Meshcat server on loopback (port 7000 or the next free), else None."""
    if not getattr(args, "meshcat", False):
        return None
    from rwalk_drake.sim.replay import create_meshcat

    meshcat = create_meshcat()
    print(
        f"rwalk {args.command}: Meshcat at {meshcat.web_url()} (live while simulating)", flush=True
    )
    return meshcat


def keep_viewer(args: argparse.Namespace, meshcat) -> None:
    """Keep the live viewer up after the run until Enter, when run from a terminal."""
    if meshcat is None:
        return
    print(
        f"rwalk {args.command}: {meshcat.web_url()} now replays the run at real speed "
        "(Meshcat's Animations controls)",
        flush=True,
    )
    if sys.stdin is not None and sys.stdin.isatty():
        try:
            input(f"rwalk {args.command}: press Enter to stop the viewer ")
        except (EOFError, KeyboardInterrupt):
            pass


def quiet_meshcat_servers() -> None:
    """Drop Drake's line on every Meshcat it serves, in this process (idempotent)."""
    logger = logging.getLogger(DRAKE_LOGGER)
    if not any(isinstance(f, DropMeshcatListening) for f in logger.filters):
        logger.addFilter(DropMeshcatListening())

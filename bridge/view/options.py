"""The ``--view``/``--save`` flags of the verbs (light: no Rerun or Zenoh import, for a fast --help).

``--view`` serves Rerun's web viewer on loopback unless ``--view-address`` names another address;
read the security note in docs/DEPLOYMENT.md before exposing it: whoever reaches the port sees the
camera and hears the conversation.
"""

from __future__ import annotations

import argparse
from pathlib import Path

LOOPBACK = "127.0.0.1"
DEFAULT_RATE_HZ = 5.0


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("view (Rerun, docs/VIEW.md)")
    group.add_argument("--view", action="store_true", help="serve a live view in Rerun's web viewer")
    group.add_argument(
        "--view-address",
        default=LOOPBACK,
        metavar="IP",
        help="address the viewer listens on (default loopback; read docs/DEPLOYMENT.md before changing)",
    )
    group.add_argument("--view-port", type=int, default=0, help="web viewer port (default: a free one)")
    group.add_argument(
        "--view-rate", type=_positive, default=DEFAULT_RATE_HZ, metavar="HZ", help="frames drawn per second"
    )
    group.add_argument("--save", type=Path, metavar="FILE.rrd", help="write the view to a Rerun recording")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value

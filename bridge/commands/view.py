"""``apprentice view``: see what the robot sees, in Rerun's web viewer (docs/VIEW.md).

A node that joins the robot's Zenoh network like any other (the same ``--connect``/``--robot``
options) and only listens, so it can run on a workstation while the robot runs elsewhere.
"""

from __future__ import annotations

import argparse

from bridge.commands.serve import add_network_arguments, settings_from
from bridge.view.options import add_view_arguments


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("view", help="a live view of the robot in Rerun's web viewer")
    add_network_arguments(parser)
    add_view_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import zenoh

    from bridge.view.attach import attached_view

    if args.save is None:
        args.view = True  # the verb is the view: --view is implied unless it only saves
    with (
        zenoh.open(settings_from(args).to_zenoh()) as session,
        attached_view(session, args.robot, args) as view,
    ):
        assert view is not None
        view.hold(f"viewing apprentice/{args.robot}/**")
    return 0

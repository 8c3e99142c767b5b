"""``apprentice chat``: a typed (or spoken) teaching conversation with the robot.

All nodes run in this process on one Zenoh session, plus the conversation node for the user's
side; with ``--connect`` the robot's nodes may run elsewhere (``--nodes`` picks which run here).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import zenoh

    from bridge.recording import SessionRecorder

from bridge.commands.serve import add_network_arguments, add_service_arguments, service_config, settings_from


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("chat", help="talk to the robot: type (or speak) and it answers")
    parser.add_argument("--speech", action="store_true", help="microphone in, espeak-ng out")
    parser.add_argument(
        "--nodes", default="all", help="robot nodes to run here (default all; none with --connect)"
    )
    parser.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the session")
    add_service_arguments(parser)
    add_network_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import zenoh

    from bridge.nodes.io import ConsoleVoice, ConversationNode, TypedInput, UtteranceSource, Voice
    from bridge.service import ALL, factories

    names = list(ALL) if args.nodes == "all" else [n for n in args.nodes.split(",") if n and n != "none"]
    config = service_config(args)
    voice = ConsoleVoice(sys.stdout)
    prompt = (lambda: print("you> ", end="", flush=True)) if sys.stdin.isatty() else None
    source: UtteranceSource
    robot_voice: Voice
    if args.speech:
        from bridge.speech.microphone import MicrophoneUnavailable
        from bridge.speech.session import spoken_conversation

        try:
            source, robot_voice = spoken_conversation()
        except MicrophoneUnavailable as exc:
            print(f"cannot listen: {exc}; run chat without --speech to type instead", file=sys.stderr)
            return 2
    else:
        source, robot_voice = TypedInput(sys.stdin, prompt), voice
    print("starting the robot ... (type 'help' to hear what it can do; Ctrl-D to quit)", file=sys.stderr)
    with zenoh.open(settings_from(args).to_zenoh()) as session:
        nodes = [factory(session, args.robot) for factory in factories(names, config)]
        recorder = _recorder(session, args)
        for node in nodes:
            node.start()
        user = ConversationNode(
            session, args.robot, source=source, voice=robot_voice, on_progress=voice.progress
        )
        user.start()
        try:
            user.finished.wait()
        except KeyboardInterrupt:
            pass
        finally:
            user.close()
            for node in reversed(nodes):
                node.close()
            if recorder is not None:
                recorder.close()
    return 0


def _recorder(session: zenoh.Session, args: argparse.Namespace) -> SessionRecorder | None:
    if args.record is None:
        return None
    from bridge.recording import SessionRecorder

    return SessionRecorder(session, args.robot, args.record)

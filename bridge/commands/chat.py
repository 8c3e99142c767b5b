"""``apprentice chat``: a typed (or spoken) teaching conversation with the robot.

All nodes run in this process on one Zenoh session, plus the conversation node for the user's
side; with ``--connect`` the robot's nodes may run elsewhere (``--nodes`` picks which run here).

Typed, the robot waits longer for an answer than the paper's 20 s (people type slower than they
speak: ``--answer-timeout``), the ``you>`` prompt is redrawn under every robot line, and lines that
start with ``:`` are chat commands (``:show SPEC``, ``:scenes``, ``:help``, ``:quit``) that never reach
the robot. "bye" ends the chat after the robot's goodbye; Ctrl-D and Ctrl-C leave at once.
"""

from __future__ import annotations

import argparse
import gc
import logging
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bridge.commands.serve import (
    add_network_arguments,
    add_service_arguments,
    check_service,
    positive,
    service_config,
    settings_from,
)
from bridge.console import PROMPT, ChatScreen
from bridge.view.options import add_view_arguments

if TYPE_CHECKING:
    import zenoh

    from bridge.node import Node
    from bridge.nodes.io import ConversationNode, Heard
    from bridge.service import ServiceConfig

log = logging.getLogger(__name__)
TYPED_ANSWER_TIMEOUT_S = 120.0  # typing an answer takes longer than saying it
SCENE_TIMEOUT_S = 60.0  # the camera renders a synthetic showing when first shown
VISION_ALIVE_S = 0.5  # a chat without a vision node (--nodes) does not wait for it
VISION_FRAMES, VISION_WAIT_S = 90, 15.0  # at most, until vision sees the object shown
HELP = """chat commands (not sent to the robot):
  :show SPEC   put something else in front of the camera, e.g. :show synthetic:banana
  :scenes      list what :show accepts
  :help        this list
  :quit        leave (so do "bye", Ctrl-D and Ctrl-C)
say "help" to hear what the robot itself can do"""


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("chat", help="talk to the robot: type (or speak) and it answers")
    parser.add_argument("--speech", action="store_true", help="microphone in, espeak-ng out")
    parser.add_argument(
        "--nodes", default="all", help="robot nodes to run here (default all; none with --connect)"
    )
    parser.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the session")
    parser.add_argument(
        "--answer-timeout",
        type=positive,
        metavar="SECONDS",
        help=f"how long the robot waits for an answer (default {TYPED_ANSWER_TIMEOUT_S:.0f} s typed, "
        "the paper's 20 s spoken)",
    )
    add_service_arguments(parser)
    add_network_arguments(parser)
    add_view_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import zenoh

    from bridge.nodes.io import ConversationNode, UtteranceSource, Voice
    from bridge.runtime import wait_until

    started = time.perf_counter()
    names = _names(args.nodes)
    # Whatever can fail at once does so before any output: a bad option is one line on stderr.
    check_service(args, names)
    tty = sys.stdin.isatty() and sys.stdout.isatty()
    screen = ChatScreen(sys.stdout, tty, typed=_typed_so_far)
    source: UtteranceSource
    voice: Voice = screen
    if args.speech:
        source, voice = _spoken(screen)
    session = zenoh.open(settings_from(args).to_zenoh())  # a port in use fails here
    print(f"starting the robot ({', '.join(names) or 'nodes elsewhere'}):", file=sys.stderr)
    print(f"  {'libraries':<10}", end="", file=sys.stderr, flush=True)
    config = service_config(args)  # imports the NLU library (spaCy): seconds
    config.dialogue = _dialogue_config(args)
    print(f"loaded in {time.perf_counter() - started:5.1f} s", file=sys.stderr)
    closers: list[Callable[[], None]] = [session.close]
    if args.record is not None:
        from bridge.recording import SessionRecorder

        closers.insert(0, SessionRecorder(session, args.robot, args.record).close)
    if args.view or args.save is not None:
        closers.insert(0, _start_view(session, args))
    saved, code = _terminal_settings(tty), 0
    try:
        nodes = _start(session, args.robot, names, config, closers)
        if not args.speech:
            source = TypedChat(screen, ChatCommands(screen, _camera_switch(session, args.robot)))
        user = ConversationNode(session, args.robot, source=source, voice=voice, on_progress=screen.progress)
        closers.insert(0, lambda: _close_user(user))
        print(
            f"ready after {time.perf_counter() - started:.1f} s ({len(nodes)} nodes here). "
            "Type to talk; :help lists the chat commands, Ctrl-D quits.",
            file=sys.stderr,
            flush=True,
        )
        user.start()
        wait_until(user.finished)
    except KeyboardInterrupt:
        pass
    except Exception as error:  # a node that cannot start: one line, as the CLI's boundary would say
        from bridge.cli import describe

        print(f"apprentice chat: {describe(error)}", file=sys.stderr)
        code = 1
    finally:
        _leave(screen, saved, farewell=code == 0)
    return _close(closers, code)


def _start_view(session: zenoh.Session, args: argparse.Namespace) -> Callable[[], None]:
    """The --view/--save view node on the chat's session (docs/VIEW.md); returns what closes it."""
    import contextlib

    from bridge.view.attach import attached_view

    stack = contextlib.ExitStack()
    stack.enter_context(attached_view(session, args.robot, args))
    return stack.close


def _names(nodes: str) -> list[str]:
    from bridge.service import ALL

    return list(ALL) if nodes == "all" else [n.strip() for n in nodes.split(",") if n.strip() and n != "none"]


def _dialogue_config(args: argparse.Namespace) -> Any:
    from dialogue.config import DialogueConfig

    # Typed input waits the typed time-out (the manager picks it by the utterance's source); spoken
    # input keeps the paper's, unless --answer-timeout is given with --speech.
    if args.speech:
        default = DialogueConfig()
        return DialogueConfig(answer_timeout_s=args.answer_timeout or default.answer_timeout_s)
    return DialogueConfig(typed_answer_timeout_s=args.answer_timeout or TYPED_ANSWER_TIMEOUT_S)


def _spoken(screen: ChatScreen) -> tuple[Any, Any]:
    """Microphone and speaker; the chat ends after the robot's goodbye, as when typing."""
    from bridge.console import CLIError
    from bridge.speech.microphone import MicrophoneUnavailable
    from bridge.speech.session import spoken_conversation

    try:
        source, voice = spoken_conversation()
    except MicrophoneUnavailable as exc:
        raise CLIError(f"cannot listen: {exc}; run chat without --speech to type instead", 2) from None
    return UntilGoodbye(source, screen.goodbye), HeardGoodbye(voice, screen.goodbye)


class HeardGoodbye:
    """A Voice that notes the robot's goodbye before saying it."""

    def __init__(self, voice: Any, goodbye: threading.Event) -> None:
        self.voice = voice
        self.goodbye = goodbye

    def say(self, text: str) -> None:
        if text.startswith("Goodbye"):
            self.goodbye.set()
        self.voice.say(text)


class UntilGoodbye:
    """An UtteranceSource that stops after the utterance the robot answered with its goodbye."""

    def __init__(self, source: Any, goodbye: threading.Event) -> None:
        self.source = source
        self.goodbye = goodbye

    def utterances(self) -> Iterator[Heard]:
        for heard in self.source.utterances():
            yield heard  # resumed once the robot has answered
            if self.goodbye.is_set():
                return

    def learn_labels(self, labels: Iterable[str]) -> None:
        """Passes the memory's labels on to the recogniser (the io node's ``LearnsLabels``)."""
        learn = getattr(self.source, "learn_labels", None)
        if learn is not None:
            learn(labels)


def _start(
    session: zenoh.Session,
    robot: str,
    names: list[str],
    config: ServiceConfig,
    closers: list[Callable[[], None]],
) -> list[Node]:
    """Start the nodes one by one, saying how long each took (the backbone and NLU take seconds)."""
    from bridge.service import FACTORIES

    nodes: list[Node] = []
    for name in names:
        began = time.perf_counter()
        print(f"  {name:<10}", end="", file=sys.stderr, flush=True)
        try:
            node = FACTORIES[name](config)(session, robot)
            node.start()
        except Exception:
            print("failed", file=sys.stderr)  # the reason follows on its own line
            raise
        nodes.append(node)
        closers.insert(0, node.close)  # closed in reverse order of start, the session last
        print(f"ready in {time.perf_counter() - began:5.1f} s", file=sys.stderr)
        similarity = getattr(node, "similarity", None)
        if similarity is not None:  # loaded now, not in the middle of the first "Is a cup a mug?"
            began = time.perf_counter()
            print(f"  {'words':<10}", end="", file=sys.stderr, flush=True)
            similarity.similarity("mug", "cup")
            print(f"ready in {time.perf_counter() - began:5.1f} s", file=sys.stderr)
    return nodes


def _camera_switch(session: zenoh.Session, robot: str) -> Callable[[str], str]:
    """``:show SPEC``: the spec checked here, then the camera node asked to switch to it; the answer
    comes once vision sees an object in the new frames (else "What is this?" typed at once found none)."""

    def show(spec: str) -> str:
        from bridge import protocol
        from bridge.node import RemoteError, RequestTimeout, request, wait_alive
        from vision.sources import SourceError, open_source
        from vision.sources.spec import EMPTY_SCENE

        try:
            open_source(spec).close()
            request(session, protocol.key(robot, protocol.CAMERA_SCENE), {"scene": spec}, SCENE_TIMEOUT_S)
        except RequestTimeout:
            return f"cannot show {spec}: the camera did not answer"
        except (SourceError, RemoteError) as error:
            return f"cannot show {spec}: {error}"
        if spec.startswith(EMPTY_SCENE) or not wait_alive(session, robot, "vision", VISION_ALIVE_S):
            return f"the camera now sees {spec}"
        return f"the camera now sees {spec}" + _vision_sees(session, robot, time.time())

    return show


def _vision_sees(session: zenoh.Session, robot: str, switched_at: float) -> str:
    """What vision makes of the first frames after a switch at ``switched_at``: a note to the message."""
    from bridge.world import TableWatch

    watch = TableWatch(session, robot)
    try:
        seen = watch.wait(
            lambda objects: watch.stamp > switched_at and any(o.in_view for o in objects),
            VISION_FRAMES,
            VISION_WAIT_S,
        )
    finally:
        watch.close()
    return "" if seen else " (vision sees no object in it yet)"


class ChatCommands:
    """The ``:`` commands of the typed chat."""

    def __init__(self, screen: ChatScreen, show: Callable[[str], str]) -> None:
        self.screen = screen
        self.show = show

    def run(self, line: str) -> bool:
        """Carry out one command line; False means leave the chat."""
        command, _, argument = line.partition(" ")
        argument = argument.strip()
        if command == ":quit":
            return False
        if command == ":help":
            self.screen.note(HELP)
        elif command == ":scenes":
            self.screen.note(_scenes())
        elif command == ":show" and argument:
            self.screen.note(f"showing {argument} ...")
            self.screen.note(self.show(argument))
        elif command == ":show":
            self.screen.note("usage: :show SPEC (see :scenes)")
        else:
            self.screen.note(f"unknown command {command}; :help lists them")
        return True


def _scenes() -> str:
    from vision.synthetic import load_catalog

    categories = ", ".join(f"synthetic:{c}" for c in load_catalog().ids())
    return (
        f"{categories}\n(synthetic:CATEGORY/INSTANCE@SESSION for another instance or table;"
        " synthetic:empty for the bare table; also pcd:PATH, images:DIR, replay:FILE.mcap)"
    )


class TypedChat:
    """The user's typed lines (an UtteranceSource): commands are run here, the rest goes to the robot."""

    def __init__(self, screen: ChatScreen, commands: ChatCommands) -> None:
        self.screen = screen
        self.commands = commands

    def utterances(self) -> Iterator[Heard]:
        from bridge.nodes.io import Heard

        while not self.screen.goodbye.is_set():
            line = self._read()
            if line is None:
                return
            text = line.strip()
            if text.startswith(":"):
                if not self.commands.run(text):
                    return
            elif text:
                yield Heard(text)

    def _read(self) -> str | None:
        """One line, None at the end of input (Ctrl-D)."""
        if not self.screen.tty:
            return sys.stdin.readline() or None
        import readline

        readline.set_pre_input_hook(self.screen.prompt_shown)
        try:
            return input(PROMPT)
        except EOFError:
            return None
        finally:
            self.screen.input_done()


def _typed_so_far() -> str:
    try:
        import readline
    except ImportError:  # no line editing on this platform: nothing typed to redraw
        return ""
    return readline.get_line_buffer()


def _terminal_settings(tty: bool) -> list[Any] | None:
    """The terminal's settings, to restore on the way out: readline changes them while it reads,
    and leaving in the middle of a read would keep them."""
    if not tty:
        return None
    import termios

    return termios.tcgetattr(sys.stdin.fileno())


def _leave(screen: ChatScreen, saved: list[Any] | None, farewell: bool) -> None:
    """Terminal restored; the farewell said unless the robot already said goodbye."""
    if saved is not None:
        import termios

        termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, saved)
    screen.input_done()
    if farewell and not screen.goodbye.is_set():
        screen.note("robot> Goodbye!")


def _close_user(user: ConversationNode) -> None:
    """The conversation node, unless its reader is still in a blocking read (Ctrl-C while the
    prompt waits): that thread cannot be woken, so the node's keys go with the session instead and
    the reader, a daemon, ends with the process."""
    if user.finished.is_set():
        user.close()


def _close(closers: list[Callable[[], None]], code: int) -> int:
    """Leave cleanly: the view, the recorder (its file closed whole), the nodes (each joining its
    threads) and the session are closed in that order, here; then the interpreter exits as usual
    (atexit handlers, threads, streams) but for its last garbage collections. Those walk every object
    the model libraries hold (spaCy, transformers, torch): after ``:quit`` or Ctrl-D the exit took
    3.2-4.5 s, the main thread in Py_FinalizeEx's finalize_modules, _PyGC_CollectNoFail (gdb; load
    7); with those objects frozen out of the collector's reach it takes 0.6-1.3 s (load 6-9; the
    os._exit used before, which skipped the atexit handlers too, 0.4 s)."""
    began = time.perf_counter()
    for close in closers:
        try:
            close()
        except Exception as error:  # leaving: a node that fails to close must not keep us here
            log.debug("closing: %s", error)
    log.info("closed in %.2f s", time.perf_counter() - began)
    gc.freeze()  # nothing is left to collect that the end of the process does not free
    return code

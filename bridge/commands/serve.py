"""``apprentice serve`` and ``apprentice router``: run nodes, or a Zenoh router, in this process."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from bridge.console import CLIError
from bridge.view.options import add_view_arguments
from vision.sources.spec import EMPTY_SCENE

if TYPE_CHECKING:
    from bridge.config import ZenohSettings
    from bridge.service import ServiceConfig


def add_network_arguments(parser: argparse.ArgumentParser) -> None:
    """The Zenoh options every networked verb shares."""
    parser.add_argument("--listen", action="append", metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT", help="e.g. tcp/192.0.2.10:7447")
    parser.add_argument("--robot", default="local", help="key-expression namespace apprentice/<robot>/")
    parser.add_argument("--zenoh-config", type=Path, metavar="FILE", help="a Zenoh JSON5 config (TLS, auth)")


def register(verbs: argparse._SubParsersAction) -> None:
    serve = verbs.add_parser("serve", help="run components as Zenoh nodes in this process")
    serve.add_argument(
        "--nodes", default="all", help="comma-separated: camera,vision,memory,nlu,dialogue,echo, or 'all'"
    )
    serve.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the session")
    add_service_arguments(serve)
    add_network_arguments(serve)
    add_view_arguments(serve)
    serve.set_defaults(func=_serve)

    router = verbs.add_parser("router", help="run a Zenoh router (no zenohd binary is needed)")
    router.add_argument("--listen", action="append", metavar="ENDPOINT", help="default tcp/127.0.0.1:7447")
    router.add_argument("--zenoh-config", type=Path, metavar="FILE", help="a Zenoh JSON5 config (TLS, auth)")
    router.set_defaults(func=_router)


def settings_from(args: argparse.Namespace) -> ZenohSettings:
    from bridge.config import ZenohSettings

    return ZenohSettings.from_args(
        listen=args.listen, connect=args.connect, robot=args.robot, config_file=args.zenoh_config
    )


def add_service_arguments(
    parser: argparse.ArgumentParser, *, scene: bool = True, memory: bool = True
) -> None:
    """What the robot's nodes run with: the scene, the memory file, the NLU backend, the features. A
    verb whose plan says what is shown (demo, test-dialogues) or that makes its own memories
    (test-dialogues) leaves those options out rather than ignore them."""
    if scene:
        parser.add_argument(
            "--scene", default=EMPTY_SCENE, help="camera source: synthetic:CATEGORY, pcd:PATH"
        )
    parser.add_argument("--rate", type=positive, default=15.0, help="camera frames per second")
    parser.add_argument(
        "--camera-downscale", type=int, choices=[1, 2, 4], default=1, help="publish 1/N of the resolution"
    )
    parser.add_argument(
        "--camera-compressed", action="store_true", help="JPEG colour + PNG depth frames (thin links)"
    )
    if memory:
        parser.add_argument(
            "--memory", type=Path, help="perceptual memory file (default $APPRENTICE_STATE_DIR/memory.sqlite)"
        )
    parser.add_argument("--nlu", choices=["rasa", "builtin"], default="rasa", help="NLU backend")
    parser.add_argument(
        "--features", default="default", help="feature extractor: default, random, handmade, PATH"
    )


def service_config(args: argparse.Namespace) -> ServiceConfig:
    from bridge.paths import state_dir
    from bridge.service import ServiceConfig
    from nlu import NLUConfig

    config = ServiceConfig(
        scene=getattr(args, "scene", EMPTY_SCENE),
        rate_hz=args.rate,
        camera_downscale=args.camera_downscale,
        camera_compressed=args.camera_compressed,
        nlu=NLUConfig(backend=args.nlu, state_dir=state_dir()),
        features=args.features,
    )
    if getattr(args, "memory", None):
        config.memory = args.memory
    return config


def positive(text: str) -> float:
    """An argparse type: a number above zero."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be above zero, got {text}")
    return value


def check_service(args: argparse.Namespace, names: Sequence[str]) -> None:
    """Fail before anything is loaded or started (that takes tens of seconds): an unknown node, a
    scene that cannot be opened, a memory file that is not a readable memory. Raises CLIError."""
    from bridge.paths import memory_path
    from bridge.service import FACTORIES

    unknown = [n for n in names if n not in FACTORIES]
    if unknown:
        raise CLIError(f"unknown node(s) {', '.join(unknown)}; known: {', '.join(FACTORIES)}")
    scene, memory = getattr(args, "scene", EMPTY_SCENE), getattr(args, "memory", None) or memory_path()
    for option, node, given in (
        ("--scene", "camera", scene != EMPTY_SCENE),
        ("--memory", "memory", memory != memory_path()),
    ):
        if given and node not in names:  # an option nothing here would read
            here = ",".join(names) or "none"
            raise CLIError(f"{option} is for the {node} node, which does not run here (--nodes {here})")
    if "camera" in names:
        from vision.sources import SourceError, open_source

        try:
            open_source(scene).close()
        except SourceError as error:
            raise CLIError(f"--scene {scene}: {error}") from None
    if "memory" in names and memory.exists():
        from gwr.memory import PerceptualMemory, PerceptualMemoryError

        try:
            PerceptualMemory(memory, create=False).close()
        except PerceptualMemoryError as error:
            raise CLIError(f"--memory {memory}: {error}") from None


def _serve(args: argparse.Namespace) -> int:
    from bridge.runtime import run_nodes
    from bridge.service import ALL, factories
    from bridge.view.attach import opened_view

    names = list(ALL) if args.nodes == "all" else [n.strip() for n in args.nodes.split(",") if n.strip()]
    check_service(args, names)
    built = factories(names, service_config(args))
    with opened_view(args) as view:  # the view node joins the served nodes on their session
        run_nodes(settings_from(args), [*built, *([view.node] if view else [])], record=args.record)
    return 0


def _router(args: argparse.Namespace) -> int:
    from bridge.config import DEFAULT_ROUTER_ENDPOINT, ZenohSettings
    from bridge.runtime import run_nodes

    settings = ZenohSettings(
        mode="router", listen=args.listen or [DEFAULT_ROUTER_ENDPOINT], config_file=args.zenoh_config
    )
    run_nodes(settings, [])
    return 0

"""Where RGB-D frames come from: ``open_source(spec, **options)`` picks the reader for a spec string.

========================================  ====================================================
``synthetic:CATEGORY[/INSTANCE][@SESSION]`` a showing of the synthetic corpus (``synthetic:empty``:
                                          the bare table); defaults instance 1, session 1
``pcd:PATH``                              an organised PCL ``.pcd`` file
``images:DIR``                            NAME_color.png + NAME_depth.png/.npy pairs, intrinsics.json
``rosbag:PATH``                           a ROS 1/2 bag (topic names as options)
``replay:FILE.mcap``                      the frames of a recorded session
``realsense[:SERIAL]``                    a live RealSense camera (needs pyrealsense2)
========================================  ====================================================

Options go to the source's constructor (for instance ``n_frames=60`` for synthetic, ``color_topic=``
for rosbag); an unknown option or spec is a :class:`SourceError` that says what is accepted. The grammar
of the spec strings has one owner, :mod:`vision.sources.spec`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from vision.sources.base import Source, SourceError
from vision.sources.spec import split_spec

__all__ = ["SCHEMES", "Source", "SourceError", "open_source"]


def _synthetic(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.synthetic import SyntheticSource

    _check(SyntheticSource.__init__, options, "synthetic")
    return SyntheticSource.from_spec(rest, **options)


def _pcd(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.pcdsource import PCDSource

    return _build(PCDSource, rest, options, "pcd")


def _images(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.images import ImageDirSource

    return _build(ImageDirSource, rest, options, "images")


def _rosbag(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.rosbag import RosbagSource

    return _build(RosbagSource, rest, options, "rosbag")


def _replay(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.replay import ReplaySource

    return _build(ReplaySource, rest, options, "replay")


def _realsense(rest: str, options: dict[str, Any]) -> Source:
    from vision.sources.realsense import RealSenseSource

    _check(RealSenseSource.__init__, options, "realsense")
    return RealSenseSource(rest, **options)


SCHEMES: dict[str, Callable[[str, dict[str, Any]], Source]] = {
    "synthetic": _synthetic,
    "pcd": _pcd,
    "images": _images,
    "rosbag": _rosbag,
    "replay": _replay,
    "realsense": _realsense,
}


def _check(init: Callable[..., Any], options: dict[str, Any], scheme: str) -> None:
    params = [p for p in inspect.signature(init).parameters if p != "self"]
    unknown = set(options) - set(params[1:] if scheme != "synthetic" else params)
    if scheme == "synthetic":
        unknown |= set(options) & {"category", "instance", "session"}
    if unknown:
        accepted = ", ".join(p for p in params[1:] if p not in ("instance", "session"))
        raise SourceError(f"{scheme}: unknown option(s) {', '.join(sorted(unknown))} (accepted: {accepted})")


def _build(cls: type[Source], rest: str, options: dict[str, Any], scheme: str) -> Source:
    if not rest:
        raise SourceError(f"{scheme}: needs a path, as in {scheme}:PATH")
    _check(cls.__init__, options, scheme)
    return cls(rest, **options)  # type: ignore[call-arg]


def open_source(spec: str, **options: Any) -> Source:
    """Open the source a spec string names (see the module docstring)."""
    scheme, rest = split_spec(spec)
    return SCHEMES[scheme](rest, options)

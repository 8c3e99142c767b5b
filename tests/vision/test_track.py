"""Particle-filter tracking on ray-cast sequences: motion, hand contact, occlusion, loss, focus, moving."""

from __future__ import annotations

import numpy as np
from test_segment import FLOOR, TABLE, Box, cube, render_scene

from vision.segment import segment
from vision.track import ParticleTracker, TrackerConfig, TrackStatus, rotation_about

SKIN = (220, 170, 140)
STILL_X, PUSHED_FROM, PUSHED_TO = -0.25, 0.05, -0.1


def _run(scenes: list[list[Box]], config: TrackerConfig | None = None):
    tracker = ParticleTracker(config)
    history = []
    for boxes in scenes:
        states = tracker.step(segment(render_scene([TABLE, FLOOR, *boxes], noise=0.001)))
        history.append((states, tracker.focus_id))
    return history


def _camera_x(states, track_id: int) -> float:
    return next(s.position[0] for s in states if s.track_id == track_id)


def test_rotation_about_is_a_rotation() -> None:
    r = rotation_about(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_follows_a_moving_object_with_one_identity() -> None:
    xs = np.linspace(-0.2, 0.1, 16)
    history = _run([[cube(x, 0.0, 0.08)] for x in xs])
    ids = {s.track_id for states, _ in history for s in states}
    assert ids == {1}
    moved = _camera_x(history[-1][0], 1) - _camera_x(history[0][0], 1)
    assert moved > 0.25  # camera x is world x for this head pose
    assert all(states[0].status is TrackStatus.TRACKING for states, _ in history)


def test_survives_a_hand_touching_and_a_short_disappearance() -> None:
    arm: Box = ((0.04, -0.05, 0.02), (0.8, 0.06, 0.05), (220, 170, 140))  # reaches in from the right
    scenes: list[list[Box]] = [[cube(0.0, 0.0, 0.08)] for _ in range(4)]
    scenes += [[cube(0.0, 0.0, 0.08), arm] for _ in range(4)]  # the hand touches the object
    scenes += [[] for _ in range(3)]  # gone (fully occluded) for three frames
    scenes += [[cube(0.0, 0.0, 0.08)] for _ in range(3)]
    history = _run(scenes)
    ids = {s.track_id for states, _ in history for s in states}
    assert ids == {1}, "the hand must not start a track and the object must keep its id"
    held = [next(s for s in states if s.track_id == 1) for states, _ in history[4:8]]
    assert all(abs(s.position[0]) < 0.03 for s in held)
    assert {next(s for s in states).status for states, _ in history[8:11]} == {TrackStatus.OCCLUDED}
    assert history[-1][0][0].status is TrackStatus.TRACKING


def test_reports_loss_and_redetects_as_a_new_track() -> None:
    config = TrackerConfig(max_missing=3)
    scenes: list[list[Box]] = [[cube(0.0, 0.0, 0.08)]] * 3 + [[]] * 5 + [[cube(0.0, 0.0, 0.08)]] * 2
    history = _run(scenes, config)
    statuses = [[(s.track_id, s.status) for s in states] for states, _ in history]
    lost_at = next(i for i, st in enumerate(statuses) if (1, TrackStatus.LOST) in st)
    assert 3 < lost_at < 8
    assert all(all(tid != 1 for tid, _ in st) for st in statuses[lost_at + 1 :])
    assert statuses[-1] == [(2, TrackStatus.TRACKING)]


def test_focus_is_the_moving_object_among_several() -> None:
    scenes = [[cube(-0.25, 0.05, 0.07), cube(0.1 + 0.015 * i, -0.05, 0.07, (30, 30, 220))] for i in range(10)]
    history = _run(scenes)
    states, focus = history[-1]
    assert len(states) == 2
    mover = max(states, key=lambda s: s.position[0])
    assert focus == mover.track_id
    assert mover.motion > 0.1 and min(s.motion for s in states) < 0.03


def test_only_object_is_the_focus() -> None:
    history = _run([[cube(0.0, 0.0, 0.08)]] * 3)
    assert history[-1][1] == history[-1][0][0].track_id


def test_fingertips_seen_before_their_arm_do_not_stay_a_track() -> None:
    mug = cube(-0.2, 0.0, 0.08)
    tips = cube(0.15, 0.0, 0.03, (220, 170, 140))
    arm: Box = ((0.16, -0.015, 0.0), (0.6, 0.03, 0.03), (220, 170, 140))  # joins the tips, off the table
    scenes = [[mug]] * 10 + [[mug, tips]] + [[mug, tips, arm]] * 3
    history = _run(scenes)
    assert {s.track_id for s in history[10][0]} == {1, 2}  # the tips alone look like a new object
    states, focus = history[-1]
    assert [s.track_id for s in states] == [1] and focus == 1


def pushed_by_a_hand() -> list[list[Box]]:
    """Two cubes; an arm reaching in from the right pushes one 15 cm left (frames 10-19), holds it
    still (20-25) and withdraws; the other never moves. 38 frames."""
    still = cube(STILL_X, 0.05, 0.07)
    xs = [PUSHED_FROM] * 10 + list(np.linspace(PUSHED_FROM, PUSHED_TO, 11)[1:]) + [PUSHED_TO] * 18
    scenes = []
    for i, x in enumerate(xs):
        pushed = cube(float(x), -0.05, 0.07, (30, 30, 220))
        arm: Box = ((float(x) + 0.035, -0.08, 0.02), (0.8, 0.06, 0.04), SKIN)
        scenes.append([still, pushed, arm] if 10 <= i < 26 else [still, pushed])
    return scenes


def test_the_object_a_hand_moves_is_moving_and_the_other_is_not() -> None:
    history = _run(pushed_by_a_hand())
    first = history[0][0]
    pushed = next(s.track_id for s in first if abs(s.position[0] - PUSHED_FROM) < 0.03)
    still = next(s.track_id for s in first if abs(s.position[0] - STILL_X) < 0.03)
    assert {s.track_id for states, _ in history for s in states} == {pushed, still}
    moving = [{s.track_id for s in states if s.moving} for states, _ in history]
    assert moving[:10] == [set()] * 10  # both standing: neither is moving
    assert moving[12:26] == [{pushed}] * 14  # pushed, then held still for 6 frames: still "moving"
    assert moving[-6:] == [set()] * 6  # a window after it stopped it is still again
    assert all(still not in m for m in moving)
    assert all(focus == pushed for _, focus in history[12:])  # the focus stays with it once it stops

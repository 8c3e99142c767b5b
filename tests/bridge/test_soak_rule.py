"""The soak's pass rule judges the whole run minute by minute (issue 17): a second track that stays
for most of a run fails it even when the first and the last minute look the same."""

from __future__ import annotations

from bridge.benchmarks.soak import MIN_EXPECTED_SHARE, track_windows, tracks_stable


def _run(counts_per_minute: list[list[int]]) -> list[tuple[float, int]]:
    """Samples spread evenly over each minute, from t = 100 s."""
    samples = []
    for minute, counts in enumerate(counts_per_minute):
        for i, n in enumerate(counts):
            samples.append((100.0 + 60.0 * minute + 60.0 * i / len(counts), n))
    return samples


def test_a_second_track_in_the_middle_fails_though_start_and_end_agree() -> None:
    minutes = [[1] * 600, [2] * 600, [2] * 600, [1] * 600]  # the 30-minute soak's shape, shortened
    windows = track_windows(_run(minutes), 100.0, 340.0, 60.0, expected=1)
    assert [w["frames"] for w in windows] == [600] * 4
    assert [w["share"] for w in windows] == [1.0, 0.0, 0.0, 1.0]
    assert not tracks_stable(windows)


def test_a_few_frames_off_pass_and_a_minute_without_frames_fails() -> None:
    off = int(600 * (1 - MIN_EXPECTED_SHARE)) - 1  # just under the allowance
    steady = [[1] * (600 - off) + [2] * off] * 3
    assert tracks_stable(track_windows(_run(steady), 100.0, 280.0, 60.0, expected=1))
    stalled = [[1] * 600, [], [1] * 600]  # vision processed nothing for a minute
    assert not tracks_stable(track_windows(_run(stalled), 100.0, 280.0, 60.0, expected=1))


def test_the_overrun_of_the_last_second_joins_the_last_window() -> None:
    windows = track_windows(_run([[1] * 600, [1] * 600]), 100.0, 220.7, 60.0, expected=1)
    assert len(windows) == 2 and windows[-1]["frames"] == 600
    assert tracks_stable(windows)
    assert not tracks_stable([])

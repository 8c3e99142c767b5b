"""The SQLite perceptual memory: persistence, atomicity under SIGKILL, export/import, clear errors."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gwr.learner import Learner, UnknownLabelError
from gwr.memory import (
    BackboneMismatchError,
    CorruptMemoryError,
    LostChangesError,
    MemoryNotFoundError,
    PerceptualMemory,
    PerceptualMemoryError,
)

REPO = Path(__file__).resolve().parents[2]
DIM = 16


def showing(label_seed: int, episode: int, n: int = 20) -> np.ndarray:
    center = np.random.default_rng(label_seed).normal(size=DIM) * 3
    return center + 0.3 * np.random.default_rng(1000 * label_seed + episode).normal(size=(n, DIM))


@pytest.fixture
def path(tmp_path: Path) -> Path:
    return tmp_path / "memory.sqlite"


def filled(path: Path) -> PerceptualMemory:
    memory = PerceptualMemory(path, backbone="resnet18-test", dim=DIM)
    for seed, label in enumerate(["mug", "cookies", "spoon"]):
        memory.learn(label, showing(seed, 0))
        memory.learn(label, showing(seed, 1))
    return memory


def test_knowledge_survives_reopening(path: Path) -> None:
    with filled(path) as memory:
        memory.alias("biscuits", "cookies")
        expected = {label: memory.learner.network(label).state() for label in memory.learner}
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as memory:
        assert [s.label for s in memory.labels()] == ["mug", "cookies", "spoon"]
        for label, state in expected.items():
            network = memory.learner.network(label)
            np.testing.assert_array_equal(network.weights, state.weights)
            np.testing.assert_array_equal(network.habituation, state.habituation)
            np.testing.assert_array_equal(network.edges, state.edges)
            np.testing.assert_array_equal(network.ages, state.ages)
            assert network.novelty_scale[0] == state.novelty_count
        assert memory.recognize(showing(1, 7, n=5)).label == "cookies"
        assert memory.learner.resolve("biscuits") == "cookies"
        stored = {s.label: s for s in memory.labels()}
        assert stored["mug"].episodes == 2 and stored["mug"].views == 40 and stored["mug"].version == 2
        assert stored["cookies"].aliases == ("biscuits",)
        assert memory._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_only_the_last_versions_are_kept(path: Path) -> None:
    with PerceptualMemory(path, backbone="b", dim=DIM, keep_versions=2) as memory:
        for episode in range(4):
            memory.learn("mug", showing(0, episode))
        versions = memory._db.execute("SELECT version FROM networks ORDER BY version").fetchall()
        assert versions == [(3,), (4,)]
        chunks = memory._db.execute("SELECT DISTINCT version FROM weight_chunks ORDER BY version").fetchall()
        assert chunks == [(3,), (4,)]


def test_forget_rename_and_merge_persist(path: Path) -> None:
    with filled(path) as memory:
        memory.forget("spoon")
        memory.rename("mug", "cup")
        memory.merge("cookies", "cup")
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as memory:
        listing = memory.labels()
        assert [s.label for s in listing] == ["cup"]
        assert listing[0].aliases == ("cookies", "mug")
        assert memory.recognize(showing(1, 9, n=5)).label == "cup"
        with pytest.raises(UnknownLabelError):
            memory.forget("spoon")


def test_another_process_changes_are_picked_up(path: Path) -> None:
    with filled(path) as first, PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as second:
        second.forget("mug")
        assert "mug" not in [s.label for s in first.labels()]
        first.learn("fork", showing(5, 0))  # reloads before writing: must not resurrect "mug"
        assert [s.label for s in second.labels()] == ["cookies", "spoon", "fork"]


def test_a_failed_write_leaves_memory_and_learner_at_the_last_commit(
    path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    memory = filled(path)
    before = memory.learner.network("mug").state()

    def broken(*args: object) -> None:
        raise sqlite3.OperationalError("disk I/O error")

    monkeypatch.setattr(PerceptualMemory, "_sync_names", broken)
    with pytest.raises(PerceptualMemoryError, match="disk I/O"):
        memory.learn("mug", showing(0, 5))
    np.testing.assert_array_equal(memory.learner.network("mug").weights, before.weights)
    assert memory.learner.episodes("mug") == 2
    memory.close()


_CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    import gwr.memory as gm
    from tests.gwr.test_memory import showing, DIM

    memory = gm.PerceptualMemory(sys.argv[1], backbone="resnet18-test", dim=DIM)
    mode = sys.argv[2]
    if mode == "block":
        memory.learn("mug", showing(0, 0))
        memory.learn("cookies", showing(1, 0))
        original = gm.PerceptualMemory._write_network
        def write_then_hang(self, db, label):
            original(self, db, label)
            print("MID", flush=True)
            time.sleep(60)
        gm.PerceptualMemory._write_network = write_then_hang
        memory.learn("mug", showing(0, 1))
    else:
        for episode in range(10_000):
            memory.learn(["mug", "cookies"][episode % 2], showing(episode % 2, episode, n=200))
            print("COMMITTED", episode + 1, flush=True)
    """
)


def _spawn(path: Path, mode: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(path), mode], cwd=REPO, env=env, stdout=subprocess.PIPE, text=True
    )


def _replay(episodes: list[tuple[str, int, int]]) -> Learner:
    learner = Learner()
    for label, seed, episode in episodes:
        learner.learn(label, showing(seed, episode) if episode < 2 else showing(seed, episode, n=200))
    return learner


@pytest.mark.slow
def test_sigkill_in_the_middle_of_a_transaction_keeps_the_last_commit(path: Path) -> None:
    child = _spawn(path, "block")
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "MID"  # rows of the new version written, not committed
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    expected = _replay([("mug", 0, 0), ("cookies", 1, 0)])
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as memory:
        assert [(s.label, s.episodes, s.version) for s in memory.labels()] == [
            ("mug", 1, 1),
            ("cookies", 1, 1),
        ]
        for label in ("mug", "cookies"):
            np.testing.assert_array_equal(
                memory.learner.network(label).weights, expected.network(label).weights
            )
        memory.learn("mug", showing(0, 1))  # and it goes on learning
        assert memory.learner.episodes("mug") == 2


@pytest.mark.slow
def test_sigkill_at_an_arbitrary_moment_leaves_a_loadable_consistent_memory(path: Path) -> None:
    child = _spawn(path, "loop")
    committed = 0
    try:
        assert child.stdout is not None
        while committed < 6:
            committed = int(child.stdout.readline().split()[1])
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as memory:
        total = sum(s.episodes for s in memory.labels())
        assert total >= committed
        episodes = [(["mug", "cookies"][e % 2], e % 2, e) for e in range(total)]
        learner = Learner()
        for label, seed, episode in episodes:
            learner.learn(label, showing(seed, episode, n=200))
        for label in learner:
            np.testing.assert_array_equal(
                memory.learner.network(label).weights, learner.network(label).weights
            )


def test_export_import_round_trip_without_pickle(path: Path, tmp_path: Path) -> None:
    export = tmp_path / "knowledge.npz"
    with filled(path) as memory:
        memory.alias("biscuits", "cookies")
        assert memory.export(export) == 3
    with np.load(export, allow_pickle=False) as data:
        assert all(data[key].dtype != object for key in data.files)
    with PerceptualMemory(tmp_path / "other.sqlite") as other:
        assert other.backbone is None
        assert other.import_(export) == ["mug", "cookies", "spoon"]
        assert other.backbone == "resnet18-test"
        assert other.recognize(showing(2, 8, n=5)).label == "spoon"
        assert other.learner.resolve("biscuits") == "cookies"
        nodes = other.learner.network("mug").n_nodes
        assert other.import_(export) == []  # the same export again: its showings are held already
        assert other.learner.network("mug").n_nodes == nodes
    with PerceptualMemory(tmp_path / "third.sqlite", backbone="resnet50", dim=DIM) as third:
        with pytest.raises(BackboneMismatchError):
            third.import_(export)
        assert len(third.learner) == 0


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 not really a zip", b"\x00" * 100])
def test_a_corrupt_export_is_a_clear_error(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(content)
    with (
        PerceptualMemory(tmp_path / "m.sqlite", backbone="b", dim=DIM) as memory,
        pytest.raises(CorruptMemoryError),
    ):
        memory.import_(bad)


def test_a_memory_made_with_another_backbone_is_refused(path: Path) -> None:
    filled(path).close()
    with pytest.raises(BackboneMismatchError, match="resnet18-test"):
        PerceptualMemory(path, backbone="resnet50-imagenet", dim=DIM)
    with pytest.raises(BackboneMismatchError):
        PerceptualMemory(path, backbone="resnet18-test", dim=DIM * 2)
    with PerceptualMemory(path) as listing:  # no backbone: read-only use such as listing works
        assert len(listing.labels()) == 3
        with pytest.raises(PerceptualMemoryError, match="backbone"):
            listing.learn("mug", showing(0, 3))


def test_a_garbage_file_is_a_clear_error(path: Path) -> None:
    path.write_bytes(os.urandom(8192))
    with pytest.raises(CorruptMemoryError):
        PerceptualMemory(path, backbone="b", dim=DIM)


def test_a_foreign_sqlite_file_is_a_clear_error(path: Path) -> None:
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE songs (title TEXT)")
    db.close()
    with pytest.raises(CorruptMemoryError, match="not an apprentice memory"):
        PerceptualMemory(path, backbone="b", dim=DIM)


def test_a_damaged_network_row_is_a_clear_error(path: Path) -> None:
    filled(path).close()
    with sqlite3.connect(path) as db:
        db.execute("UPDATE weight_chunks SET data = substr(data, 1, 10) WHERE class_id = 2")
    db.close()
    with pytest.raises(CorruptMemoryError, match="cookies"):
        PerceptualMemory(path, backbone="resnet18-test", dim=DIM)


def test_a_truncated_database_is_a_clear_error(path: Path) -> None:
    with filled(path) as memory:
        for episode in range(2, 12):
            memory.learn("mug", showing(0, episode, n=200))
        memory._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptMemoryError):
        PerceptualMemory(path, backbone="resnet18-test", dim=DIM)


def test_missing_memory_is_not_created_on_request(path: Path) -> None:
    with pytest.raises(MemoryNotFoundError):
        PerceptualMemory(path, create=False)
    assert not path.exists()


def test_threads_can_share_one_memory(path: Path) -> None:
    memory = filled(path)
    errors: list[BaseException] = []

    def work(seed: int) -> None:
        try:
            for episode in range(5):
                memory.learn(f"thing {seed}", showing(10 + seed, episode))
                memory.recognize(showing(seed % 3, 50 + episode, n=3))
        except BaseException as error:  # collected for the assertion below
            errors.append(error)

    threads = [threading.Thread(target=work, args=(seed,)) for seed in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    memory.close()
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as reopened:
        assert {s.label: s.episodes for s in reopened.labels()}["thing 2"] == 5


def test_knowledge_cli_lists_aliases_and_exports(
    path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from bridge.commands import knowledge

    filled(path).close()
    parser = argparse.ArgumentParser()
    knowledge.register(parser.add_subparsers(dest="verb"))

    def cli(*argv: str) -> tuple[int, str]:
        args = parser.parse_args(["knowledge", *argv, "--memory", str(path)])
        code = args.func(args)
        return code, capsys.readouterr().out

    assert cli("alias", "biscuits", "Cookies")[0] == 0
    code, out = cli("list", "--json")
    listing = json.loads(out)
    assert code == 0 and listing["backbone"] == "resnet18-test"
    assert [(item["label"], item["aliases"]) for item in listing["labels"]][1] == ("cookies", ["biscuits"])
    assert cli("forget", "spoon")[0] == 0
    assert cli("forget", "spoon")[0] == 1  # unknown now: one clear line, exit 1
    export = tmp_path / "k.npz"
    code, out = cli("export", str(export), "--json")
    assert code == 0 and json.loads(out)["labels"] == 2 and export.exists()


def test_another_schema_version_is_a_clear_error(path: Path) -> None:
    filled(path).close()
    with sqlite3.connect(path) as db:
        db.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    db.close()
    with pytest.raises(CorruptMemoryError, match="schema version 1"):
        PerceptualMemory(path, backbone="resnet18-test", dim=DIM)


# ------------------------------------------------ bad files (issue 17: F3, F4, the WAL flip)


def _foreign_sqlite(path: Path) -> None:
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE songs (title TEXT)")
        db.execute("INSERT INTO songs VALUES ('la')")
    db.close()


def _corrupt_memory(path: Path) -> None:
    """A real memory with one page of its weights overwritten (found by SQLite's integrity check)."""
    with filled(path) as memory:
        memory._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(path.read_bytes())
    data[-4096 + 8 : -8] = b"\x55" * (4096 - 16)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "make",
    [
        lambda p: p.write_bytes(os.urandom(8192)),
        _foreign_sqlite,
        _corrupt_memory,
        lambda p: p.write_bytes(b"SQLite format 3\x00" + b"\x00" * 84),
    ],
    ids=["garbage", "foreign-sqlite", "corrupt-memory", "header-only"],
)
def test_a_refused_file_is_left_byte_identical(path: Path, make: Any) -> None:
    """F4: opening wrote WAL mode into a foreign or corrupt file (header bytes 18-19 and more)
    before refusing it; a refused file must not change at all, and nothing is left beside it."""
    make(path)
    before, beside = path.read_bytes(), sorted(p.name for p in path.parent.iterdir())
    with pytest.raises(CorruptMemoryError):
        PerceptualMemory(path, backbone="b", dim=DIM)
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == beside


def test_a_zero_byte_file_is_refused_and_left_empty(path: Path) -> None:
    """F4: an empty file was taken for a new memory and the schema written into it (0 -> 49,152
    bytes). A new memory is only ever made whole by the robot, so an empty file is not one."""
    path.touch()
    with pytest.raises(CorruptMemoryError, match="empty"):
        PerceptualMemory(path, backbone="b", dim=DIM)
    assert path.stat().st_size == 0


def test_a_new_memory_is_made_whole_with_nothing_left_beside_it(path: Path) -> None:
    PerceptualMemory(path, backbone="b", dim=DIM).close()
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]
    with sqlite3.connect(path) as db:
        assert dict(db.execute("SELECT key, value FROM meta"))["format"] == "apprentice-perceptual-memory"
    db.close()


@pytest.mark.parametrize("dim", ["sixteen", "-3", "0", "1e9"])
def test_a_bad_stored_dimension_is_a_clear_error(path: Path, dim: str) -> None:
    """F3: a bad ``meta.dim`` was a ValueError traceback even in ``knowledge list``."""
    filled(path).close()
    with sqlite3.connect(path) as db:
        db.execute("UPDATE meta SET value = ? WHERE key = 'dim'", (dim,))
    db.close()
    before = path.read_bytes()
    with pytest.raises(CorruptMemoryError, match="dimension"):
        PerceptualMemory(path)
    assert path.read_bytes() == before


def _copy_while_open(memory: PerceptualMemory, target: Path) -> None:
    """The memory's files as a kill -9 would leave them: the main file, the WAL and the commit record."""
    for source in memory.path.parent.iterdir():
        if source.name.startswith(memory.path.name) and not source.name.endswith("-shm"):
            (target / source.name).write_bytes(source.read_bytes())


def test_a_flipped_byte_in_the_wal_that_drops_a_commit_is_detected(path: Path, tmp_path: Path) -> None:
    """SQLite ends a WAL at the first frame whose checksum fails: a flipped byte in the last
    committed frame silently dropped the last object learned. The commit count recorded beside the
    memory after each commit is checked at open, and the loss is said."""
    copy = tmp_path / "copy"
    copy.mkdir()
    with filled(path) as memory:
        memory.learn("bowl", showing(7, 0))
        _copy_while_open(memory, copy)
    wal = copy / (path.name + "-wal")
    data = bytearray(wal.read_bytes())
    assert len(data) > 4096, "the last commit must still be in the WAL for this test"
    data[-100] ^= 0xFF
    wal.write_bytes(bytes(data))
    with pytest.raises(LostChangesError, match="lost"):
        PerceptualMemory(copy / path.name, backbone="resnet18-test", dim=DIM)
    (copy / (path.name + ".commits")).unlink()  # the remedy the message names: accept it as it is
    with PerceptualMemory(copy / path.name, backbone="resnet18-test", dim=DIM) as accepted:
        assert "bowl" not in [s.label for s in accepted.labels()]


def test_an_intact_wal_after_a_kill_is_no_loss(path: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    copy.mkdir()
    with filled(path) as memory:
        memory.learn("bowl", showing(7, 0))
        _copy_while_open(memory, copy)
    with PerceptualMemory(copy / path.name, backbone="resnet18-test", dim=DIM) as reopened:
        assert [s.label for s in reopened.labels()] == ["mug", "cookies", "spoon", "bowl"]


def test_a_memory_that_cannot_be_created_is_a_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    with pytest.raises(PerceptualMemoryError, match="cannot create"):
        PerceptualMemory(blocker / "memory.sqlite", backbone="b", dim=DIM)

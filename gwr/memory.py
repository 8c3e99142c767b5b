"""The perceptual memory: learned networks persisted in SQLite (standard library, WAL mode).

Layout (schema version 2; version 1 lacked the showing statistics):

* ``meta``: format tag, schema version, backbone id and feature dimension the memory was made with;
* ``classes``: one row per label (text, episode count, current network version, timestamps);
* ``aliases``: synonyms, each pointing at a class;
* ``networks``: one row per class *and version*: firing counters, edges and ages as little-endian
  arrays (bytes), sample and novelty statistics; the last ``keep_versions`` versions are kept;
* ``weight_chunks``: the node weights of each network version, split into blobs of at most 64 MB
  (SQLite refuses blobs above 1 GB, i.e. about 60k nodes of 4096-d).

Bad files: a memory is only ever made whole (schema and format tag written into a temporary file that
is then linked into place), so an empty file is never one and is refused, like any file that is not
an SQLite apprentice memory. Every file is checked read-only (``mode=ro``) before it is opened for
writing: a foreign or damaged file is refused byte-identical, WAL mode never written into it.

SQLite ends its write-ahead log at the first frame whose checksum fails, so one flipped byte in
``memory.sqlite-wal`` would silently drop the last commits. Each change therefore counts itself in
``meta.commits``, the count is recorded after the commit in ``memory.sqlite.commits`` beside the file,
and a memory holding fewer commits than recorded is refused (:class:`LostChangesError`) naming the loss.

Every change (a learning episode, forget, alias, rename, merge, import) is one ``BEGIN IMMEDIATE``
transaction: a crash or kill at any moment leaves the last committed knowledge intact, and the write
lock plus ``PRAGMA data_version`` keep several processes (the robot service and ``apprentice
knowledge``) consistent: a memory reloads what another process committed before changing anything.

Export/import uses one portable ``.npz`` (arrays plus a JSON manifest stored as UTF-8 bytes), read with
``allow_pickle=False``: no pickle anywhere.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sqlite3
import threading
import time
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from gwr.config import LearnerConfig
from gwr.learner import Learner, LearnResult, Recognition
from gwr.network import GWRNetwork, NetworkState

logger = logging.getLogger(__name__)

FORMAT = "apprentice-perceptual-memory"
SCHEMA_VERSION = 2
_CHUNK_BYTES = 1 << 26
T = TypeVar("T")

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE classes (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    label TEXT NOT NULL UNIQUE,
    episodes INTEGER NOT NULL,
    version INTEGER NOT NULL,
    created REAL NOT NULL,
    updated REAL NOT NULL
);
CREATE TABLE aliases (
    alias TEXT PRIMARY KEY,
    class_id INTEGER NOT NULL REFERENCES classes(id) ON DELETE CASCADE
);
CREATE TABLE networks (
    class_id INTEGER NOT NULL REFERENCES classes(id) ON DELETE CASCADE,
    version INTEGER NOT NULL,
    created REAL NOT NULL,
    nodes INTEGER NOT NULL,
    dim INTEGER NOT NULL,
    habituation BLOB NOT NULL,
    edges BLOB NOT NULL,
    ages BLOB NOT NULL,
    samples INTEGER NOT NULL,
    novelty_count INTEGER NOT NULL,
    novelty_sum REAL NOT NULL,
    novelty_sq_sum REAL NOT NULL,
    showing_count INTEGER NOT NULL,
    showing_sum REAL NOT NULL,
    PRIMARY KEY (class_id, version)
);
CREATE TABLE weight_chunks (
    class_id INTEGER NOT NULL,
    version INTEGER NOT NULL,
    chunk INTEGER NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (class_id, version, chunk),
    FOREIGN KEY (class_id, version) REFERENCES networks(class_id, version) ON DELETE CASCADE
);
"""


class PerceptualMemoryError(Exception):
    """Base of the perceptual memory's errors."""


class CorruptMemoryError(PerceptualMemoryError):
    """The file is not a readable apprentice memory (or export), or its contents are inconsistent."""


class BackboneMismatchError(PerceptualMemoryError):
    """The memory was made with another feature backbone (or dimension) than the one in use."""

    def __init__(self, stored: str, stored_dim: int | None, wanted: str, wanted_dim: int | None) -> None:
        super().__init__(
            f"this memory was learned with backbone {stored!r} ({stored_dim}-d features) but the "
            f"current backbone is {wanted!r} ({wanted_dim}-d): features of two backbones cannot be mixed; "
            "run with the features it was learned with (--features), or start a new memory file "
            "(--memory NEW.sqlite) and teach the objects again"
        )
        self.stored, self.wanted = stored, wanted


class LostChangesError(CorruptMemoryError):
    """The memory holds fewer commits than were recorded beside it: committed changes were lost
    (a damaged write-ahead log, or an older copy of the file put back)."""


class MemoryNotFoundError(PerceptualMemoryError):
    """No memory exists at the path and creating one was not asked for."""


@dataclass(frozen=True)
class StoredLabel:
    """A class as the memory lists it."""

    label: str
    aliases: tuple[str, ...]
    nodes: int
    views: int
    episodes: int
    version: int
    created: float
    updated: float


def _is_corruption(error: sqlite3.Error) -> bool:
    name = getattr(error, "sqlite_errorname", "")
    return name in {"SQLITE_CORRUPT", "SQLITE_NOTADB"} or "malformed" in str(error)


def _translate(path: Path, error: sqlite3.Error) -> PerceptualMemoryError:
    if _is_corruption(error):
        return CorruptMemoryError(f"{path} is corrupt or not an apprentice memory: {error}")
    return PerceptualMemoryError(f"cannot use the memory at {path}: {error}")


class PerceptualMemory:
    """A learner whose every change is persisted, atomically, in one SQLite file.

    ``backbone`` and ``dim`` identify the features (``None`` to accept whatever the file says, e.g. for
    listing); learning needs both. ``create=False`` refuses to make a new file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        backbone: str | None = None,
        dim: int | None = None,
        config: LearnerConfig | None = None,
        create: bool = True,
        keep_versions: int = 2,
    ) -> None:
        self.path = Path(path)
        self.config = config or LearnerConfig()
        if keep_versions < 1:
            raise ValueError("keep_versions must be at least 1")
        self.keep_versions = keep_versions
        if not create and not self.path.exists():
            raise MemoryNotFoundError(f"no perceptual memory at {self.path}")
        self._named_backbone = backbone is not None
        self._lock = threading.RLock()  # one connection shared by the caller's threads: one user at a time
        self._db = self._guard(lambda: self._connect())
        try:
            self.backbone, self.dim = self._guard(lambda: self._check_meta(backbone, dim))
            self.learner = Learner(self.config, self.dim)
            self._ids: dict[str, int] = {}
            self._guard(self._load)
        except BaseException:
            self._db.close()
            raise

    # ---------------------------------------------------------- plumbing

    def _guard(self, action: Callable[[], T]) -> T:
        try:
            return action()
        except sqlite3.Error as error:
            raise _translate(self.path, error) from error

    def _connect(self) -> sqlite3.Connection:
        """A new memory made whole, or an existing one checked read-only, then opened for writing."""
        if not self.path.exists():
            _create(self.path)
        _inspect(self.path)
        db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
        try:
            db.execute("PRAGMA foreign_keys = ON")
            db.execute("PRAGMA journal_mode = WAL").fetchone()  # a no-op: every memory is made in WAL mode
            db.execute("PRAGMA synchronous = FULL")
        except BaseException:
            db.close()
            raise
        return db

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> PerceptualMemory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic change; on any failure the learner is reloaded from the last commit."""
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as error:
                raise _translate(self.path, error) from error
            try:
                self._reload_if_changed()
                yield self._db
                commits = _count_commit(self._db)
                self._db.execute("COMMIT")
                self._version_seen = self._data_version()
                _record_commits(self.path, commits)
            except BaseException as error:
                with contextlib.suppress(sqlite3.Error):
                    self._db.execute("ROLLBACK")
                with contextlib.suppress(sqlite3.Error, PerceptualMemoryError):
                    self._load()
                if isinstance(error, sqlite3.Error):
                    raise _translate(self.path, error) from error
                raise

    def _refresh(self) -> None:
        """Before reading: pick up what another process committed."""
        with self._lock:
            self._guard(self._reload_if_changed)

    def _data_version(self) -> int:
        return int(self._db.execute("PRAGMA data_version").fetchone()[0])

    def _reload_if_changed(self) -> None:
        if self._data_version() != self._version_seen:
            logger.info("memory %s changed in another process: reloading", self.path)
            self._load()

    # -------------------------------------------------------------- meta

    def _check_meta(self, backbone: str | None, dim: int | None) -> tuple[str | None, int | None]:
        # format, schema version and dimension were checked read-only by _inspect when opening
        meta = dict(self._db.execute("SELECT key, value FROM meta").fetchall())
        stored = meta.get("backbone")
        stored_dim = int(meta["dim"]) if meta.get("dim") else None
        if (
            stored is not None
            and backbone is not None
            and (stored != backbone or dim not in (None, stored_dim))
        ):
            raise BackboneMismatchError(stored, stored_dim, backbone, dim)
        if stored is None and backbone is not None:
            if dim is None:
                raise ValueError("a backbone id needs its feature dimension")
            self._write_meta({"backbone": backbone, "dim": str(dim)})
            return backbone, dim
        return stored, stored_dim

    def _write_meta(self, values: dict[str, str]) -> None:
        self._db.execute("BEGIN IMMEDIATE")
        self._db.executemany("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", values.items())
        self._db.execute("COMMIT")

    # ----------------------------------------------------------- loading

    def _load(self) -> None:
        """Rebuild the learner from the committed state."""
        learner = Learner(self.config, self.dim)
        ids: dict[str, int] = {}
        rows = self._db.execute(
            "SELECT c.id, c.label, c.episodes, c.version, n.nodes, n.dim, n.habituation, n.edges, n.ages,"
            " n.samples, n.novelty_count, n.novelty_sum, n.novelty_sq_sum, n.showing_count, n.showing_sum"
            " FROM classes c JOIN networks n ON n.class_id = c.id AND n.version = c.version ORDER BY c.id"
        ).fetchall()
        aliases: dict[int, list[str]] = {}
        for alias, class_id in self._db.execute("SELECT alias, class_id FROM aliases"):
            aliases.setdefault(class_id, []).append(alias)
        for row in rows:
            class_id, label = row[0], row[1]
            network = self._network_from_row(row)
            learner.restore(label, network, int(row[2]), tuple(aliases.get(class_id, ())))
            ids[label] = class_id
        if len(learner) != self._db.execute("SELECT COUNT(*) FROM classes").fetchone()[0]:
            raise CorruptMemoryError(f"{self.path}: a class has lost its current network version")
        self.learner, self._ids = learner, ids
        self._version_seen = self._data_version()

    def _network_from_row(self, row: tuple[Any, ...]) -> GWRNetwork:
        class_id, label, _, version, nodes, dim = row[:6]
        chunks = self._db.execute(
            "SELECT data FROM weight_chunks WHERE class_id = ? AND version = ? ORDER BY chunk",
            (class_id, version),
        ).fetchall()
        try:
            weights = _from_bytes(b"".join(c[0] for c in chunks), "<f4", (nodes, dim))
            state = NetworkState(
                weights=weights,
                habituation=_from_bytes(row[6], "<f4", (nodes,)),
                edges=_from_bytes(row[7], "<i4", (-1, 2)),
                ages=_from_bytes(row[8], "<i4", (-1,)),
                samples=int(row[9]),
                novelty_count=int(row[10]),
                novelty_sum=float(row[11]),
                novelty_sq_sum=float(row[12]),
                showing_count=int(row[13]),
                showing_sum=float(row[14]),
            )
            return GWRNetwork.from_state(state, self.config.gwr)
        except ValueError as error:
            raise CorruptMemoryError(f"{self.path}: the network of {label!r} is damaged: {error}") from error

    # ------------------------------------------------------------ writing

    def _write_network(self, db: sqlite3.Connection, label: str) -> None:
        """Store the learner's current network of ``label`` as a new version of its class row."""
        network = self.learner.network(label)
        episodes = self.learner.episodes(label)
        now = time.time()
        class_id = self._ids.get(label)
        if class_id is None:
            cursor = db.execute(
                "INSERT INTO classes (label, episodes, version, created, updated) VALUES (?, ?, 1, ?, ?)",
                (label, episodes, now, now),
            )
            class_id = int(cursor.lastrowid or 0)
            self._ids[label] = class_id
            version = 1
        else:
            version = db.execute("SELECT version FROM classes WHERE id = ?", (class_id,)).fetchone()[0] + 1
            db.execute(
                "UPDATE classes SET label = ?, episodes = ?, version = ?, updated = ? WHERE id = ?",
                (label, episodes, version, now, class_id),
            )
        state = network.state()
        db.execute(
            "INSERT INTO networks VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                class_id, version, now, network.n_nodes, network.dim,
                state.habituation.astype("<f4").tobytes(), state.edges.astype("<i4").tobytes(),
                state.ages.astype("<i4").tobytes(), state.samples, state.novelty_count,
                state.novelty_sum, state.novelty_sq_sum, state.showing_count, state.showing_sum,
            ),
        )  # fmt: skip
        weights = state.weights.astype("<f4")
        rows = max(1, _CHUNK_BYTES // max(1, weights.shape[1] * 4))
        db.executemany(
            "INSERT INTO weight_chunks VALUES (?, ?, ?, ?)",
            (
                (class_id, version, i, weights[start : start + rows].tobytes())
                for i, start in enumerate(range(0, weights.shape[0], rows))
            ),
        )
        db.execute(
            "DELETE FROM networks WHERE class_id = ? AND version <= ?",
            (class_id, version - self.keep_versions),
        )

    def _sync_names(self, db: sqlite3.Connection) -> None:
        """Bring class labels, deletions and aliases in line with the learner."""
        current = set(self.learner)
        gone = [cid for label, cid in self._ids.items() if label not in current]
        db.executemany("DELETE FROM classes WHERE id = ?", ((cid,) for cid in gone))
        self._ids = {label: cid for label, cid in self._ids.items() if label in current}
        db.execute("DELETE FROM aliases")
        db.executemany(
            "INSERT INTO aliases (alias, class_id) VALUES (?, ?)",
            (
                (alias, self._ids[label])
                for alias, label in self.learner.aliases().items()
                if label in self._ids
            ),
        )

    # --------------------------------------------------------- operations

    def learn(self, label: str, features: ArrayLike) -> LearnResult:
        """Learn one showing and commit it as one transaction (all of it or, after a crash, none)."""
        self._require_backbone()
        self.learner.prepare(features)  # bad input fails here, before any lock or state change
        with self._transaction() as db:
            result = self.learner.learn(label, features)
            self._write_network(db, result.label)
            self._sync_names(db)
        return result

    def absorb(self, label: str, network: GWRNetwork, episodes: int = 1) -> str:
        """Add a network learned elsewhere (e.g. by an evaluation run) to ``label``, in one transaction."""
        self._require_backbone()
        if network.dim != self.dim:
            raise ValueError(f"network has {network.dim} dimensions, this memory uses {self.dim}")
        with self._transaction() as db:
            key = self.learner.absorb(label, network, episodes)
            self._write_network(db, key)
            self._sync_names(db)
        return key

    def recognize(self, features: ArrayLike) -> Recognition:
        """Recognise a showing with the committed knowledge (reloaded if another process changed it)."""
        with self._lock:
            self._refresh()
            return self.learner.recognize(features)

    def forget(self, label: str) -> str:
        with self._transaction() as db:
            key = self.learner.forget(label)
            self._sync_names(db)
        return key

    def alias(self, alias: str, label: str) -> str:
        with self._transaction() as db:
            key = self.learner.alias(alias, label)
            self._sync_names(db)
        return key

    def rename(self, label: str, new_label: str) -> str:
        with self._transaction() as db:
            old = self.learner.resolve(label)
            key = self.learner.rename(label, new_label)
            if old in self._ids and old != key:
                self._ids[key] = self._ids.pop(old)
                db.execute(
                    "UPDATE classes SET label = ?, updated = ? WHERE id = ?",
                    (key, time.time(), self._ids[key]),
                )
            self._sync_names(db)
        return key

    def merge(self, source: str, target: str) -> str:
        with self._transaction() as db:
            key = self.learner.merge(source, target)
            self._sync_names(db)
            self._write_network(db, key)
        return key

    def labels(self) -> list[StoredLabel]:
        """Every class with aliases, sizes, version and timestamps."""
        with self._lock:
            self._refresh()
            return self._listing()

    def _listing(self) -> list[StoredLabel]:
        times = {
            cid: (version, created, updated)
            for cid, version, created, updated in self._db.execute(
                "SELECT id, version, created, updated FROM classes"
            )
        }
        listing = []
        for info in self.learner.labels():
            version, created, updated = times[self._ids[info.label]]
            listing.append(
                StoredLabel(
                    info.label, info.aliases, info.nodes, info.views, info.episodes, version, created, updated
                )
            )
        return listing

    def _require_backbone(self) -> None:
        if not self._named_backbone or self.dim is None:
            raise PerceptualMemoryError(
                f"{self.path} was opened without naming the backbone: it cannot learn from features"
            )

    # ------------------------------------------------------ export/import

    def export(self, path: str | os.PathLike[str]) -> int:
        """Write every class to one portable ``.npz`` (written to a temporary file, then renamed)."""
        with self._lock:
            self._refresh()
            return self._export(Path(path))

    def _export(self, target: Path) -> int:
        arrays: dict[str, np.ndarray] = {}
        classes = []
        for i, info in enumerate(self._listing()):
            state = self.learner.network(info.label).state()
            prefix = f"c{i}"
            arrays[f"{prefix}_weights"] = state.weights
            arrays[f"{prefix}_habituation"] = state.habituation
            arrays[f"{prefix}_edges"] = state.edges
            arrays[f"{prefix}_ages"] = state.ages
            classes.append(
                {
                    "key": prefix, "label": info.label, "aliases": list(info.aliases),
                    "episodes": info.episodes, "samples": state.samples,
                    "novelty_count": state.novelty_count, "novelty_sum": state.novelty_sum,
                    "novelty_sq_sum": state.novelty_sq_sum, "showing_count": state.showing_count,
                    "showing_sum": state.showing_sum, "created": info.created, "updated": info.updated,
                }
            )  # fmt: skip
        manifest = {
            "format": FORMAT + "-export", "schema_version": SCHEMA_VERSION,
            "backbone": self.backbone, "dim": self.dim, "exported": time.time(), "classes": classes,
        }  # fmt: skip
        arrays["manifest"] = np.frombuffer(json.dumps(manifest).encode("utf-8"), dtype=np.uint8)
        temporary = target.with_name(target.name + ".part")
        with open(temporary, "wb") as handle:
            np.savez(handle, allow_pickle=False, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
        return len(classes)

    def import_(self, path: str | os.PathLike[str]) -> list[str]:
        """Add the classes of an export; a label that exists already is merged with the imported one."""
        return self.import_report(path).imported

    def import_report(self, path: str | os.PathLike[str]) -> ImportReport:
        """``import_``, saying also which classes were skipped: a class whose showings this memory
        already holds (imported before, or exported from this very state) is not added again, so
        importing one export twice changes nothing."""
        manifest, states = read_export(path)
        backbone, dim = manifest["backbone"], manifest["dim"]
        if self.backbone is None and backbone is not None:
            self.backbone, self.dim = self._guard(lambda: self._check_meta(backbone, dim))
            self.learner.dim = self.dim
        elif backbone != self.backbone or dim != self.dim:
            raise BackboneMismatchError(str(backbone), dim, str(self.backbone), self.dim)
        report = ImportReport([], [])
        with self._transaction() as db:
            held = self._held_showings(db)
            for entry, state in zip(manifest["classes"], states, strict=True):
                digest = _digest(state)
                if digest in held:
                    report.skipped.append(entry["label"])
                    continue
                held.add(digest)
                try:
                    network = GWRNetwork.from_state(state, self.config.gwr)
                except ValueError as error:
                    raise CorruptMemoryError(
                        f"{path}: class {entry['label']!r} is damaged: {error}"
                    ) from error
                label = self.learner.absorb(entry["label"], network, int(entry["episodes"]))
                for alias in entry["aliases"]:
                    if alias not in self.learner:
                        self.learner.alias(alias, label)
                self._write_network(db, label)
                report.imported.append(label)
            self._sync_names(db)
            db.execute(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                (IMPORTED_KEY, json.dumps(sorted(held))),
            )
        return report

    def _held_showings(self, db: sqlite3.Connection) -> set[str]:
        """Digests of the networks imported so far and of every class as it stands now."""
        row = db.execute("SELECT value FROM meta WHERE key = ?", (IMPORTED_KEY,)).fetchone()
        held = set(json.loads(row[0])) if row else set()
        return held | {_digest(self.learner.network(label).state()) for label in self.learner}


IMPORTED_KEY = "imported_networks"  # meta: digests of the imported classes (import is idempotent)


@dataclass(frozen=True)
class ImportReport:
    imported: list[str]  # labels that received knowledge
    skipped: list[str]  # labels of the export this memory already held


def _digest(state: NetworkState) -> str:
    """Identifies a class's learned showings: the network's arrays and sample count."""
    hasher = hashlib.sha256(str(state.samples).encode())
    for array in (state.weights, state.edges):
        hasher.update(np.ascontiguousarray(array).tobytes())
    return hasher.hexdigest()[:32]


def read_export(path: str | os.PathLike[str]) -> tuple[dict[str, Any], list[NetworkState]]:
    """Read and validate an export file; ``CorruptMemoryError`` when it is not one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            manifest = json.loads(bytes(data["manifest"]).decode("utf-8"))
            if manifest.get("format") != FORMAT + "-export":
                raise CorruptMemoryError(f"{path} is not an apprentice knowledge export")
            states = [
                NetworkState(
                    weights=np.asarray(data[f"{c['key']}_weights"], dtype=np.float32),
                    habituation=np.asarray(data[f"{c['key']}_habituation"], dtype=np.float32),
                    edges=np.asarray(data[f"{c['key']}_edges"], dtype=np.int32),
                    ages=np.asarray(data[f"{c['key']}_ages"], dtype=np.int32),
                    samples=int(c["samples"]),
                    novelty_count=int(c["novelty_count"]),
                    novelty_sum=float(c["novelty_sum"]),
                    novelty_sq_sum=float(c["novelty_sq_sum"]),
                    showing_count=int(c["showing_count"]),
                    showing_sum=float(c["showing_sum"]),
                )
                for c in manifest["classes"]
            ]
    except CorruptMemoryError:
        raise
    except FileNotFoundError:
        raise
    except (
        OSError,
        EOFError,
        ValueError,
        KeyError,
        TypeError,
        zipfile.BadZipFile,
        UnicodeDecodeError,
    ) as error:
        raise CorruptMemoryError(f"{path} is not a readable apprentice knowledge export: {error}") from error
    for c, state in zip(manifest["classes"], states, strict=True):
        if state.weights.ndim != 2 or (manifest.get("dim") and state.weights.shape[1] != manifest["dim"]):
            raise CorruptMemoryError(
                f"{path}: class {c['label']!r} has weights of shape {state.weights.shape}"
            )
    return manifest, states


_SQLITE_MAGIC = b"SQLite format 3\x00"
_MAX_DIM = 1 << 20


def _create(path: Path) -> None:
    """Make a new, empty memory whole: schema and format tag go into a temporary file that is then
    linked into place, so whatever lies at a memory's path was complete when it got there (a kill
    mid-creation leaves only the temporary file)."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.new")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        db = sqlite3.connect(temporary, isolation_level=None)
        try:
            db.execute("PRAGMA journal_mode = WAL").fetchone()
            db.executescript(
                f"BEGIN IMMEDIATE;{_SCHEMA}"
                f"INSERT INTO meta VALUES ('format', '{FORMAT}'), ('schema_version', '{SCHEMA_VERSION}'),"
                f" ('created', '{_now()}'), ('commits', '0');COMMIT;"
            )
        finally:
            db.close()  # the last connection: the WAL is checkpointed into the file and removed
        with contextlib.suppress(FileExistsError):  # another process made it meanwhile: theirs is used
            os.link(temporary, path)
    except sqlite3.Error as error:
        raise _translate(path, error) from error
    except OSError as error:  # no folder, no permission, or a file system without hard links
        raise PerceptualMemoryError(f"cannot create a memory at {path}: {error}") from error
    finally:
        for leftover in ("", "-wal", "-shm"):
            with contextlib.suppress(OSError):
                os.unlink(f"{temporary}{leftover}")


def _inspect(path: Path) -> None:
    """Refuse, reading only, a file that is not a whole apprentice memory; nothing is written into a
    refused file (SQLite is opened with ``mode=ro``), so it stays byte-identical."""
    with open(path, "rb") as handle:
        header = handle.read(len(_SQLITE_MAGIC))
    if not header:
        raise CorruptMemoryError(
            f"{path} is an empty file, not an apprentice memory (the robot never makes an empty one):"
            " remove it to start a new memory there"
        )
    if header != _SQLITE_MAGIC:
        raise CorruptMemoryError(f"{path} is not an apprentice memory (not an SQLite database)")
    absent = [side for side in (Path(f"{path}-wal"), Path(f"{path}-shm")) if not side.exists()]
    try:
        _inspect_sqlite(path)
    except PerceptualMemoryError:
        for side in absent:  # a read-only look at a WAL file may create these: a refusal leaves none
            with contextlib.suppress(FileNotFoundError):
                side.unlink()
        raise


def _inspect_sqlite(path: Path) -> None:
    try:
        with contextlib.closing(
            sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=30.0)
        ) as db:
            meta = _identity(path, db)
            check = db.execute("PRAGMA quick_check").fetchone()
    except sqlite3.Error as error:
        raise _translate(path, error) from error
    if check is None or check[0] != "ok":
        raise CorruptMemoryError(f"{path} failed SQLite's integrity check: {check}")
    _check_commits(path, meta)


def _identity(path: Path, db: sqlite3.Connection) -> dict[str, str]:
    """The meta table of an apprentice memory of this schema version with a sound dimension."""
    tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    meta = dict(db.execute("SELECT key, value FROM meta").fetchall()) if "meta" in tables else {}
    if meta.get("format") != FORMAT:
        raise CorruptMemoryError(f"{path} is an SQLite file but not an apprentice memory")
    if meta.get("schema_version") != str(SCHEMA_VERSION):
        raise CorruptMemoryError(
            f"{path} was written with memory schema version {meta.get('schema_version')}, this"
            f" apprentice reads version {SCHEMA_VERSION}: export it with that version or start anew"
        )
    dim = meta.get("dim")
    if dim is not None and not (dim.isdigit() and 0 < int(dim) <= _MAX_DIM):
        raise CorruptMemoryError(f"{path} is damaged: its feature dimension {dim!r} is not a size")
    commits = meta.get("commits", "0")
    if not commits.isdigit():
        raise CorruptMemoryError(f"{path} is damaged: its commit count {commits!r} is not a count")
    return meta


def _commits_file(path: Path) -> Path:
    return path.with_name(path.name + ".commits")


def _count_commit(db: sqlite3.Connection) -> dict[str, str]:
    """Count this transaction's commit in the memory itself; the record to keep beside it."""
    db.execute(
        "INSERT INTO meta (key, value) VALUES ('commits', '1')"
        " ON CONFLICT (key) DO UPDATE SET value = CAST(value AS INTEGER) + 1"
    )
    return dict(db.execute("SELECT key, value FROM meta WHERE key IN ('created', 'commits')").fetchall())


def _record_commits(path: Path, meta: dict[str, str]) -> None:
    """After a commit: the count, beside the memory, outside its WAL (a lost record only weakens the
    check, so failing to write it is a warning, not an error of the committed change)."""
    record = _commits_file(path)
    temporary = record.with_name(f"{record.name}.{os.getpid()}.{threading.get_ident()}.part")
    try:
        temporary.write_text(json.dumps({"created": meta.get("created"), "commits": int(meta["commits"])}))
        os.replace(temporary, record)
    except OSError as error:
        logger.warning("cannot record the commit count of %s in %s: %s", path, record, error)


def _check_commits(path: Path, meta: dict[str, str]) -> None:
    """LostChangesError when the memory holds fewer commits than recorded after its last commit."""
    record = _commits_file(path)
    try:
        recorded = json.loads(record.read_text())
        wanted = int(recorded["commits"])
    except FileNotFoundError:
        return
    except (OSError, ValueError, KeyError, TypeError) as error:
        logger.warning("ignoring the unreadable commit record %s: %s", record, error)
        return
    if recorded.get("created") != meta.get("created"):
        return  # the record of another memory that was at this path: the next commit replaces it
    have = int(meta.get("commits", "0"))
    if have < wanted:
        raise LostChangesError(
            f"{path} lost its last {wanted - have} committed change(s) ({have} of {wanted} commits are"
            f" left: its write-ahead log {path.name}-wal is damaged, or an older copy was put back);"
            f" remove {record} to use the memory as it is"
        )


def _from_bytes(blob: bytes, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    itemsize = np.dtype(dtype).itemsize
    count = int(np.prod([s for s in shape if s >= 0])) if -1 not in shape else None
    if len(blob) % itemsize or (count is not None and len(blob) != count * itemsize):
        raise ValueError(f"a stored array has {len(blob)} bytes, expected shape {shape} of {dtype}")
    array = np.frombuffer(blob, dtype=dtype)
    if -1 in shape and array.size % int(np.prod([s for s in shape if s > 0])):
        raise ValueError(f"a stored array of {array.size} values does not fit shape {shape}")
    return array.reshape(shape).astype(dtype[1:], copy=True)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


__all__ = [
    "BackboneMismatchError",
    "CorruptMemoryError",
    "LostChangesError",
    "MemoryNotFoundError",
    "PerceptualMemory",
    "PerceptualMemoryError",
    "StoredLabel",
    "read_export",
]

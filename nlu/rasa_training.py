"""Training Rasa NLU models and calibrating their out-of-scope threshold, cached by content hash.

`rasa train nlu` takes tens of seconds, so a model is trained only when the training data, the Rasa
pipeline or the Rasa installation changes: the cache key is a hash of all three.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sklearn.model_selection import StratifiedKFold

from nlu import corpus, fallback
from nlu.corpus import Example
from nlu.rasa_env import RasaEnv, RasaUnavailable, stop
from nlu.result import IntentScore
from nlu.text import normalise

log = logging.getLogger(__name__)
FOLDS_SCRIPT = Path(__file__).resolve().parent / "rasa_folds.py"
_LOG_TAIL = 2000


def model_key(env: RasaEnv, train_file: Path, config_file: Path) -> str:
    digest = hashlib.sha256()
    for part in (train_file.read_bytes(), config_file.read_bytes(), str(env.executable.resolve()).encode()):
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()[:16]


def train(env: RasaEnv, train_file: Path, config_file: Path, timeout_s: float) -> Path:
    """The cached model for these inputs, training it with `rasa train nlu` if needed."""
    key = model_key(env, train_file, config_file)
    model = env.models_dir / f"nlu-{key}.tar.gz"
    if model.is_file():
        log.info("Rasa model cached: %s", model)
        return model
    partial = f"partial-{key}-{os.getpid()}"
    command = [
        str(env.executable), "train", "nlu", "--nlu", str(train_file), "--config", str(config_file),
        "--out", str(env.models_dir), "--fixed-model-name", partial,
    ]  # fmt: skip
    log.info("training Rasa NLU model %s (once per change of data or config)", key)
    _run(env, command, timeout_s, env.state_dir / "train.log")
    produced = env.models_dir / f"{partial}.tar.gz"
    if not produced.is_file():
        raise RasaUnavailable(f"`rasa train nlu` produced no model (see {env.state_dir / 'train.log'})")
    os.replace(produced, model)  # atomic: an interrupted training never leaves a model behind
    return model


def calibrated_threshold(
    env: RasaEnv, train_file: Path, config_file: Path, folds: int, timeout_s: float
) -> float:
    """The out-of-scope threshold from ``folds``-fold cross-validation of Rasa, cached beside the model."""
    cache = env.models_dir / f"threshold-{model_key(env, train_file, config_file)}-{folds}.json"
    if cache.is_file():
        return float(json.loads(cache.read_text())["threshold"])
    examples = corpus.load(train_file)
    rankings = cross_validate(env, examples, config_file, folds, timeout_s)
    threshold = fallback.calibrate(rankings, [ex.intent for ex in examples])
    partial = cache.with_suffix(f".{os.getpid()}.partial")
    partial.write_text(json.dumps({"threshold": threshold, "folds": folds}))
    os.replace(partial, cache)
    log.info("Rasa out-of-scope threshold calibrated on %d folds: %.2f", folds, threshold)
    return threshold


def cross_validate(
    env: RasaEnv, examples: Sequence[Example], config_file: Path, folds: int, timeout_s: float, seed: int = 0
) -> list[list[IntentScore]]:
    """Held-out rankings of every example, from Rasa models trained on the other folds (one process)."""
    gold = np.array([ex.intent for ex in examples])
    splits = list(StratifiedKFold(folds, shuffle=True, random_state=seed).split(np.zeros(len(gold)), gold))
    with tempfile.TemporaryDirectory(dir=env.work_dir) as tmp:
        root = Path(tmp)
        spec_folds = []
        for i, (train_idx, test_idx) in enumerate(splits):
            path = root / f"train{i}.yml"
            path.write_text(corpus.dump(examples[j] for j in train_idx), encoding="utf-8")
            spec_folds.append({"train": str(path), "texts": [normalise(examples[j].text) for j in test_idx]})
        spec = {"config": str(config_file), "out": str(root / "models"), "folds": spec_folds}
        (root / "spec.json").write_text(json.dumps(spec))
        command = [str(env.python), str(FOLDS_SCRIPT), str(root / "spec.json"), str(root / "result.json")]
        # Fold models are thrown away: no training cache, so no sharing of Rasa's cache database.
        _run(env, command, timeout_s, env.state_dir / "folds.log", {"RASA_MAX_CACHE_SIZE": "0"})
        results = json.loads((root / "result.json").read_text())
    out: list[list[IntentScore]] = [[] for _ in examples]
    for (_, test_idx), fold in zip(splits, results, strict=True):
        for j, ranking in zip(test_idx, fold, strict=True):
            out[j] = [IntentScore(str(r["name"]), float(r["confidence"])) for r in ranking]
    return out


def _run(
    env: RasaEnv,
    command: list[str],
    timeout_s: float,
    log_file: Path,
    extra_env: dict[str, str] | None = None,
) -> None:
    """Run a Rasa command to its end; it is killed on time-out and on any interruption of the wait
    (a shutdown), so no training outlives the caller's interest in it."""
    with log_file.open("wb") as out:
        try:
            process = env.spawn(command, out, extra_env)
        except OSError as exc:
            raise RasaUnavailable(f"cannot run {command[0]}: {exc}") from exc
        try:
            code = process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired as exc:
            raise RasaUnavailable(
                f"{Path(command[0]).name} {command[1]} timed out after {timeout_s:.0f} s"
            ) from exc
        finally:
            stop(process, grace_s=0)
    if code != 0:
        tail = log_file.read_bytes()[-_LOG_TAIL:].decode("utf-8", "replace")
        raise RasaUnavailable(f"{' '.join(command[:3])} failed with exit code {code}:\n{tail}")

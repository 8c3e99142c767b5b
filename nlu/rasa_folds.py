"""Cross-validation inside Rasa's own interpreter (Python 3.10, .venv-rasa): never imported by apprentice.

``python rasa_folds.py SPEC.json RESULT.json``: for every fold in SPEC, train an NLU model on the fold's
training file with Rasa's API and rank the fold's held-out texts with it. One process for all folds
saves Rasa's ~10 s import per fold. The held-out rankings calibrate the out-of-scope threshold and
give `apprentice nlu test --backend rasa` its cross-validation figures.
"""

from __future__ import annotations

import asyncio
import json
import sys
from typing import Any


async def _rank_all(model_path: str, texts: list[str]) -> list[list[dict[str, Any]]]:
    from rasa.core.agent import Agent

    agent = Agent.load(model_path)
    rankings = []
    for text in texts:
        parsed = await agent.parse_message(text)
        rankings.append(
            [{"name": r["name"], "confidence": r["confidence"]} for r in parsed["intent_ranking"]]
        )
    return rankings


def main(spec_path: str, result_path: str) -> int:
    from rasa.model_training import train_nlu

    with open(spec_path, encoding="utf-8") as f:
        spec = json.load(f)
    results = []
    for i, fold in enumerate(spec["folds"]):
        model = train_nlu(spec["config"], fold["train"], spec["out"], fixed_model_name=f"fold{i}")
        if model is None:
            raise RuntimeError(f"rasa trained no model for fold {i}")
        results.append(asyncio.run(_rank_all(model, fold["texts"])))
    with open(result_path, "w", encoding="utf-8") as f:
        json.dump(results, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))

"""Names Whisper misspelled, corrected by sound against a general English lexicon of nouns.

Whisper tiny.en hears a new object's name by its sound but often writes it as no one would
("this is a T-cadle", "it's a dark screw"). The correction looks for the English words that sound
most like what Whisper wrote, where a name would stand in the sentence the grammar heard
("this is a <object>"), and weighs how well they sound against how likely they are as a name.

* **Lexicon**: the words of the CMU pronouncing dictionary that pocketsphinx ships (its US-English
  model) which that model's trigram LM has seen right after "a" or "the", less its 150 commonest
  words (function words: "the the" is in it) — about 31,000 nouns and adjectives, none chosen by
  hand; a name is one or two of them ("tea kettle").
* **Sound**: ARPAbet phones from the dictionary (espeak-ng's for a word it lacks, "cadle" or
  "frisbees"), compared by an edit distance in which similar sounds (two vowels, "t"/"d") cost half.
* **Prior**: the LM's probability of the words after the carrier's last two ("is a tea kettle").

The candidate with the least ``distance - prior_weight * ln P`` wins, Whisper's own words among them
(at their own distance, 0); the weights were tuned on one half of the new names in
bridge.speech.open_evaluation and checked on the other (docs/SPEECH.md).
"""

from __future__ import annotations

import collections
import functools
import itertools
import math
import re
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pocketsphinx

_MODEL = Path(pocketsphinx.get_model_path()) / "en-us"
_DICTIONARY = _MODEL / "cmudict-en-us.dict"
_LM = _MODEL / "en-us.lm.bin"
_LN_BASE = math.log(1.0001)  # pocketsphinx's log base: its scores are log_1.0001
_IMPOSSIBLE = -536870912  # the LM's score of a word it does not know
_ARTICLES = ("a", "the")
_FUNCTION_WORDS = 150  # the LM's commonest words left out of the lexicon

VOWELS = ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW")
CONSONANTS = (
    "B", "CH", "D", "DH", "F", "G", "HH", "JH", "K", "L", "M", "N", "NG", "P", "R", "S", "SH", "T",
    "TH", "V", "W", "Y", "Z", "ZH",
)  # fmt: skip
PHONES = VOWELS + CONSONANTS
_INDEX = {p: i for i, p in enumerate(PHONES)}
# Consonants that differ in one feature (voicing, place) and that espeak's voices blur.
_NEAR = (
    ("P", "B"), ("T", "D"), ("K", "G"), ("F", "V"), ("S", "Z"), ("TH", "DH"), ("SH", "ZH"),
    ("CH", "JH"), ("M", "N"), ("N", "NG"), ("T", "TH"), ("D", "DH"), ("S", "SH"), ("L", "R"),
    ("W", "V"), ("F", "TH"), ("Z", "ZH"),
)  # fmt: skip
# espeak-ng's phoneme mnemonics (``espeak-ng -x``) as ARPAbet, longest first.
_ESPEAK = (
    ("aI@", "AY ER"), ("aU@", "AW ER"), ("aU3", "AW ER"), ("i@3", "IH R"), ("i@", "IH R"),
    ("e@", "EH R"), ("A@", "AA R"), ("o@", "AO R"), ("O@", "AO R"), ("U@", "UH R"), ("aI", "AY"),
    ("aU", "AW"), ("eI", "EY"), ("oU", "OW"), ("OI", "OY"), ("tS", "CH"), ("dZ", "JH"), ("3:", "ER"),
    ("A:", "AA"), ("O:", "AO"), ("i:", "IY"), ("u:", "UW"), ("@L", "AH L"), ("n-", "N"), ("r-", "R"),
    ("aa", "AE"), ("a#", "AH"), ("I#", "IH"), ("I2", "IH"), ("@2", "AH"), ("@5", "AH"), ("t#", "T"),
    ("a", "AE"), ("A", "AA"), ("E", "EH"), ("e", "EH"), ("I", "IH"), ("i", "IY"), ("0", "AA"),
    ("O", "AO"), ("o", "OW"), ("U", "UH"), ("u", "UW"), ("V", "AH"), ("@", "AH"), ("3", "ER"),
    ("p", "P"), ("b", "B"), ("t", "T"), ("d", "D"), ("k", "K"), ("g", "G"), ("f", "F"), ("v", "V"),
    ("T", "TH"), ("D", "DH"), ("s", "S"), ("z", "Z"), ("S", "SH"), ("Z", "ZH"), ("h", "HH"),
    ("m", "M"), ("n", "N"), ("N", "NG"), ("l", "L"), ("r", "R"), ("j", "Y"), ("w", "W"), ("x", "K"),
    ("L", "L"), ("?", "T"),
)  # fmt: skip
_ESPEAK_PATTERN = re.compile("|".join(re.escape(k) for k, _ in _ESPEAK))
_ESPEAK_PHONES = dict(_ESPEAK)


class LexiconUnavailable(RuntimeError):
    """pocketsphinx's dictionary or LM cannot be read, or espeak-ng is missing."""


@dataclass(frozen=True)
class NameConfig:
    """``prior_weight``: phone edits one unit of ln P is worth; ``max_distance``: per phone of the
    heard name, beyond which nothing in the lexicon is near enough to replace it; ``shortlist``: words
    kept per part of a name before the pairs are scored."""

    prior_weight: float = 0.15
    max_distance: float = 0.35
    shortlist: int = 12


@dataclass(frozen=True)
class Candidate:
    words: tuple[str, ...]
    distance: float
    log_prior: float

    @property
    def text(self) -> str:
        return " ".join(self.words)


def _substitution_costs() -> npt.NDArray[np.float64]:
    costs = np.ones((len(PHONES), len(PHONES)))
    costs[: len(VOWELS), : len(VOWELS)] = 0.5
    for a, b in _NEAR:
        costs[_INDEX[a], _INDEX[b]] = costs[_INDEX[b], _INDEX[a]] = 0.5
    np.fill_diagonal(costs, 0.0)
    return costs


_SUBSTITUTE = _substitution_costs()
# A schwa, "h" or "r" comes and goes between accents and spellings; other vowels less so.
_INDEL = np.array([0.5 if p in ("AH", "HH", "R") else 0.8 if p in VOWELS else 1.0 for p in PHONES])


def prefix_distances(heard: Sequence[int], words: npt.NDArray[np.int32]) -> list[npt.NDArray[np.float64]]:
    """Weighted edit distance from ``heard[:i]`` to every row of ``words`` (phone indices, one
    length), for every i from 0 to ``len(heard)``: the rows of one dynamic-programming table."""
    n_words, length = words.shape
    inserted = _INDEL[words]
    row = np.zeros((n_words, length + 1))
    row[:, 1:] = np.cumsum(inserted, axis=1)
    out = [row[:, length]]
    for phone in heard:
        substituted = _SUBSTITUTE[phone][words]
        new = np.empty_like(row)
        new[:, 0] = row[:, 0] + _INDEL[phone]
        for j in range(1, length + 1):
            new[:, j] = np.minimum(
                np.minimum(row[:, j] + _INDEL[phone], new[:, j - 1] + inserted[:, j - 1]),
                row[:, j - 1] + substituted[:, j - 1],
            )
        row = new
        out.append(row[:, length])
    return out


def distance(heard: Sequence[int], phones: Sequence[int]) -> float:
    """Weighted edit distance between two phone sequences."""
    return float(prefix_distances(heard, np.array([phones], np.int32))[-1][0])


def carrier_costs(carrier: Sequence[int], heard: Sequence[int]) -> list[float]:
    """Edit distance of ``carrier`` to ``heard[:j]`` for every j: where the carrier ends in ``heard``."""
    if not carrier:
        return [float(_INDEL[list(heard[:j])].sum()) for j in range(len(heard) + 1)]
    return [float(d[0]) for d in prefix_distances(heard, np.array([carrier], np.int32))]


class NameLexicon:
    """The lexicon of the module doc: words by phone count, the LM for the prior, sounds of any text."""

    def __init__(self, config: NameConfig | None = None) -> None:
        self.config = config or NameConfig()
        self.pronunciations = _read_dictionary(_DICTIONARY)
        try:
            self._lm = pocketsphinx.NGramModel.readfile(str(_LM))
        except (RuntimeError, ValueError, OSError) as exc:
            raise LexiconUnavailable(f"cannot read the pocketsphinx LM {_LM}: {exc}") from None
        seen = [w for w in self.pronunciations if self._after_article(w)]
        # The commonest words are function words ("the", "of", "and": the LM saw "the the"), not names.
        by_frequency = sorted(seen, key=lambda w: self._lm.prob([w]), reverse=True)
        nouns = by_frequency[_FUNCTION_WORDS:]
        # A word the LM lacks (Whisper's "frisbees"?) is as likely as its rarest word.
        self._unknown = min(self._lm.prob([w]) for w in nouns)
        self._by_length = _grouped(nouns, self.pronunciations)

    def __len__(self) -> int:
        return sum(len(words) for words, _ in self._by_length.values())

    def nouns(self) -> list[str]:
        """The lexicon's words."""
        return [w for words, _ in self._by_length.values() for w in words]

    def phones(self, text: str) -> list[int]:
        """ARPAbet phone indices of ``text``: the dictionary's, espeak-ng's for words it lacks."""
        out: list[int] = []
        for word in text.split():
            known = self.pronunciations.get(word)
            out += known if known is not None else _espeak_phones(word)
        return out

    def log_prior(self, words: Sequence[str], history: str) -> float:
        """ln P(words | history) by the LM (word by word, each given the two before it)."""
        history_words = history.split()
        total = 0
        for word in words:
            score = self._lm.prob([word, *reversed(history_words[-2:])])
            total += score if score > _IMPOSSIBLE else self._unknown
            history_words.append(word)
        return total * _LN_BASE

    def nearest_to_prefixes(
        self, heard: Sequence[int], k: int, reverse: bool = False
    ) -> list[list[tuple[str, float]]]:
        """For every i, the ``k`` words that sound most like ``heard[:i]`` (index 0: nothing); with
        ``reverse`` (``heard`` reversed too) the words' phones are read backwards: suffixes.

        One edit-distance table per word length serves every prefix: its row i is ``heard[:i]``'s."""
        found: list[list[tuple[str, float]]] = [[] for _ in range(len(heard) + 1)]
        for length, (words, phones) in self._by_length.items():
            if length > len(heard) + 2:
                continue
            table = prefix_distances(heard, np.ascontiguousarray(phones[:, ::-1]) if reverse else phones)
            for i, dist in enumerate(table):
                if i and abs(i - length) <= 2:
                    nearest = np.argpartition(dist, k)[:k] if len(dist) > k else range(len(dist))
                    found[i] += [(words[j], float(dist[j])) for j in nearest]
        return [sorted(f, key=lambda item: item[1])[:k] for f in found]

    def candidates(self, heard: Sequence[int], history: str, extra: Iterable[str] = ()) -> list[Candidate]:
        """Names of one or two words that sound like ``heard``, and the ``extra`` ones (known labels)."""
        k = self.config.shortlist
        heads = self.nearest_to_prefixes(heard, k)
        tails = self.nearest_to_prefixes(heard[::-1], k, reverse=True)
        pairs: list[tuple[tuple[str, ...], float]] = [((w,), d) for w, d in heads[len(heard)]]
        for cut in range(2, len(heard) - 1):
            pairs += [((h, t), dh + dt) for h, dh in heads[cut] for t, dt in tails[len(heard) - cut]]
        for label in extra:
            phones = self.phones(label)
            if phones:
                pairs.append((tuple(label.split()), distance(heard, phones)))
        best: dict[tuple[str, ...], float] = {}
        for words, dist in pairs:
            best[words] = min(dist, best.get(words, math.inf))
        return [Candidate(w, d, self.log_prior(w, history)) for w, d in best.items()]

    def best_name(self, heard: Sequence[int], history: str, extra: Iterable[str] = ()) -> Candidate | None:
        """The candidate with the least cost (module doc), or None when none is near enough."""
        limit = self.config.max_distance * len(heard)
        near = [c for c in self.candidates(heard, history, extra) if c.distance <= limit]
        if not near:
            return None
        return min(near, key=self.cost)

    def cost(self, candidate: Candidate) -> float:
        return candidate.distance - self.config.prior_weight * candidate.log_prior

    def _after_article(self, word: str) -> bool:
        """Whether the LM has seen ``word`` right after "a" or "the" (a bigram of its own, not a back-off)."""
        alone = self._lm.prob([word])
        if alone <= _IMPOSSIBLE:
            return False
        return any(abs(self._lm.prob([word, a]) - alone - self._backoff(a)) > 2 for a in _ARTICLES)

    @functools.cache  # noqa: B019 - one lexicon per recogniser, two articles
    def _backoff(self, article: str) -> int:
        """The LM's back-off weight of ``article``: P(w | article) - P(w) for a word never seen after
        it, the commonest such difference over a sample of the dictionary."""
        sample = itertools.islice(self.pronunciations, 0, None, 20)
        alone = ((w, self._lm.prob([w])) for w in sample)
        differences = (self._lm.prob([w, article]) - p for w, p in alone if p > _IMPOSSIBLE)
        return collections.Counter(differences).most_common(1)[0][0]


def _read_dictionary(path: Path) -> dict[str, list[int]]:
    """Word -> phone indices of its first pronunciation; words of letters only."""
    out: dict[str, list[int]] = {}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise LexiconUnavailable(f"cannot read the pronouncing dictionary {path}: {exc}") from None
    for line in lines:
        word, *phones = line.split()
        if word.isalpha() and word not in out and all(p in _INDEX for p in phones):
            out[word] = [_INDEX[p] for p in phones]
    return out


def _grouped(
    words: Iterable[str], pronunciations: dict[str, list[int]]
) -> dict[int, tuple[list[str], npt.NDArray[np.int32]]]:
    by_length: dict[int, list[str]] = {}
    for word in words:
        by_length.setdefault(len(pronunciations[word]), []).append(word)
    return {
        n: (group, np.array([pronunciations[w] for w in group], np.int32)) for n, group in by_length.items()
    }


def _espeak_phones(word: str) -> list[int]:
    """espeak-ng's pronunciation of a word the dictionary lacks, as phone indices."""
    try:
        mnemonics = subprocess.run(
            ["espeak-ng", "-v", "en-us", "-q", "-x", "--", word],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        raise LexiconUnavailable(f"espeak-ng could not pronounce {word!r}: {exc}") from None
    phones = [p for m in _ESPEAK_PATTERN.findall(mnemonics) for p in _ESPEAK_PHONES[m].split()]
    return [_INDEX[p] for p in phones]


@dataclass(frozen=True)
class Carrier:
    """The words the grammar heard around the name ("this is a" ... ""): where to look for it."""

    before: tuple[str, ...]
    after: tuple[str, ...] = ()


def corrected_name(
    lexicon: NameLexicon, carrier: Carrier, heard: str, labels: Iterable[str] = ()
) -> Candidate | None:
    """The name in Whisper's ``heard`` sentence, as the lexicon's best sounding-alike words.

    The carrier's phones are aligned to the start (and end) of ``heard``'s; what lies between is the
    name's sound. Whisper's own words there are a candidate too (at distance 0, so a name the lexicon
    lacks, spelled right, stays). None when ``heard`` leaves no sound for a name."""
    words = heard.split()
    sounds = [lexicon.phones(w) for w in words]
    phones = [p for s in sounds for p in s]
    start = _carrier_end(lexicon.phones(" ".join(carrier.before)), phones)
    end = len(phones) - _carrier_end(lexicon.phones(" ".join(carrier.after))[::-1], phones[::-1])
    if end - start < 2:
        return None
    own = " ".join(_words_between(words, sounds, start, end)).removeprefix("the ").removeprefix("a ")
    history = " ".join(carrier.before[-2:])
    return lexicon.best_name(phones[start:end], history, [*labels, own] if own else labels)


def _words_between(words: Sequence[str], sounds: Sequence[Sequence[int]], start: int, end: int) -> list[str]:
    """The words whose phones lie mostly between ``start`` and ``end``."""
    out, position = [], 0
    for word, sound in zip(words, sounds, strict=True):
        middle = position + len(sound) / 2
        if start <= middle < end:
            out.append(word)
        position += len(sound)
    return out


def _carrier_end(carrier: Sequence[int], phones: Sequence[int]) -> int:
    """Where ``carrier`` ends in ``phones``: the prefix it is nearest to (the longest on a tie)."""
    costs = carrier_costs(carrier, phones)
    return max(range(len(costs)), key=lambda j: (-round(costs[j], 6), j))

# Rasa NLU pipeline for apprentice's `rasa` backend (trained with `rasa train nlu`).
# spaCy's small English model has no word vectors, so Rasa's SpacyFeaturizer cannot be used:
# sparse word (1-2) and character (1-4) n-gram counts feed a logistic regression instead (trains in
# seconds, ~14 ms per parse over HTTP). Out-of-scope is decided by apprentice on the returned
# ranking with a calibrated threshold (docs/NLU.md), so no FallbackClassifier is configured here.
recipe: default.v1
language: en
assistant_id: apprentice
pipeline:
  - name: WhitespaceTokenizer
  - name: CountVectorsFeaturizer
    min_ngram: 1
    max_ngram: 2
  - name: CountVectorsFeaturizer
    analyzer: char_wb
    min_ngram: 1
    max_ngram: 4
  - name: LogisticRegressionClassifier
    max_iter: 1000
    solver: lbfgs
    tol: 0.0001
    random_state: 42
    ranking_length: 20
policies: []

"""CLI verbs: every module here defines ``register(subparsers)`` and is discovered by bridge.cli.

Modules import heavy libraries inside their handlers, so ``apprentice --help`` stays fast.
"""

"""Benchmarks behind ``apprentice bench NAME``: every module here defines NAME, HELP,
``add_arguments(parser)`` and ``run(args) -> dict`` (a JSON-ready result)."""

"""Reproducible benchmarks of the project; run ``python -m benchmarks NAME``.

Each benchmark module has ``run(...) -> dict`` (the figures) and ``main(argv) -> int`` (the CLI:
prints a table, writes JSON and Markdown to ``--out``, default ``out/bench/``).
"""

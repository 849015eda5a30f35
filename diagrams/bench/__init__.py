"""``coop bench``: the reference runs side by side, where a control tick goes,
and the stability-check throughput (``command.py`` says what it measures).

Performance targets and notes live in ``benchmarks/README.md``.
"""

from coopmanip.diagrams.bench.command import register  # noqa: F401 - the CLI entry

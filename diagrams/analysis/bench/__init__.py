"""``coop bench``: the reference runs side by side, where a control tick goes,
and the stability-check throughput (``suite.py`` says what it measures).

Performance targets and notes live in ``benchmarks/README.md``.
"""

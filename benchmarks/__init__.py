"""The benchmark suite of dualarm_alloc, beside the library (as qpbenchmark beside qpsolvers).

Run it from a checkout, at the repository root::

    python -m benchmarks --out benchmarks/results     # refresh the committed results
    python -m benchmarks --quick                      # a smoke run, into a fresh folder

``sets`` builds the seeded scenario sets, ``peers`` what a user would write
instead, ``runner`` times and checks every method against a reference cascade,
``report`` writes the Markdown report, ``longrun`` the 1e5-step stability run.
The library itself ships no benchmark code.
"""

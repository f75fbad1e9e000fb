# SPDX-License-Identifier: MIT
"""libtvid through cffi: the compiled library in double and float, its pipeline, d2c and
detectors as Python objects (:mod:`tvid.lib.pipeline`), the bus node (:mod:`tvid.lib.node`).
It imports nothing of the simulator, the experiment or the command line (the step benchmark,
which feeds it a simulated run, is :mod:`tvid.bench`)."""

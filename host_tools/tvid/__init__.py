# SPDX-License-Identifier: MIT
"""tvid: host tools of libtvid — online identification of pilot adaptation.

- ``tvid.d2c``, ``tvid.Config``, ``tvid.Detector``, ``tvid.Pipeline``, ``tvid.InnovationDetector``:
  the C library through cffi
- ``tvid.sim``: plant simulator with a synthetic pilot
- ``tvid.cli``: the ``tvid`` command (``tvid --help``)
"""
from tvid.lib.pipeline import (PARAMS, D2C, Config, Detection, Detector, DetectorKind, Pipeline, RunResult, Step, Verdict,
                               TvidError, d2c, status_name)
from tvid.lib.trace import TraceDetector, gate_mask
from tvid.lib.innov import Innovation, InnovationDetector

__version__ = "0.1.0"
__all__ = ["PARAMS", "D2C", "Config", "Detection", "Detector", "DetectorKind", "Pipeline", "RunResult", "Step", "Verdict",
           "TraceDetector", "TvidError", "d2c", "gate_mask", "status_name", "Innovation", "InnovationDetector"]

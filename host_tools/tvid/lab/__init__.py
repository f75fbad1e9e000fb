# SPDX-License-Identifier: MIT
"""``tvid lab``: the paper's compensatory tracking task in a browser, identified live by libtvid,
every run recorded with its truth (issue 22).

One job per module:

- :mod:`~tvid.lab.protocol`: the session plan (training runs, conditions in seeded random order,
  run-ins, rests);
- :mod:`~tvid.lab.vehicle`: the controlled element and forcing function of one run, one sample
  at a time (the simulator's task, :mod:`tvid.sim.task`);
- :mod:`~tvid.lab.clock`: the 100 Hz sample clock on absolute deadlines and its timing
  statistics;
- :mod:`~tvid.lab.messages`: what the participant's and the experimenter's sockets may send,
  checked;
- :mod:`~tvid.lab.estimators`: where a run's live estimates come from (libtvid in this process,
  or ``tvid-fw`` over the bus with ``--bus``, :mod:`tvid.bus.live`);
- :mod:`~tvid.lab.liverun`: one run sample by sample (vehicle, live estimator, recording);
- :mod:`~tvid.lab.realtime`: ``--realtime``, the scheduling of the clock's thread;
- :mod:`~tvid.lab.record`: a run written in the project's run format (CSV, MAT, JSON) and read back;
- :mod:`~tvid.lab.score`: a folder of recorded runs scored with the experiment's rule;
- :mod:`~tvid.lab.session`: the session's state (protocol, current run, clients);
- :mod:`~tvid.lab.server`: the ASGI application (starlette) and its server (uvicorn);
- ``static/``: the participant's and the experimenter's pages (plain HTML/JS, no build step).
"""

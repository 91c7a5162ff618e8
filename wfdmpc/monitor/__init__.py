"""Live web monitor of a deployment, and replay of a run directory (``wfdmpc monitor``).

:mod:`~wfdmpc.monitor.state` keeps what is known (no I/O), :mod:`~wfdmpc.monitor.replay`
feeds it from a run's files, ``agents.monitor_role`` from the bus, and
:mod:`~wfdmpc.monitor.server` serves it (Bokeh, the ``[monitor]`` extra).
"""

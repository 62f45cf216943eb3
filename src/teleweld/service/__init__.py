"""The real-time service of the cell (``teleweld serve``), its pose source and the whole cell.

* :mod:`~teleweld.service._config` -- the TOML configuration into frozen dataclasses.
* :mod:`~teleweld.service._rsilink` -- :class:`RsiLink`: KUKA RSI behind the
  :class:`~teleweld.cell.RobotLink` protocol (socket, parse, reply, IPOC and late counts).
* :mod:`~teleweld.service._inputs` -- :class:`InputSockets`: pose and footswitch datagrams
  into a cycle's input.
* :mod:`~teleweld.service._pageinput` -- :class:`PageInput`: the operator page's presses and
  holds from its own channel (a Unix socket only this user reaches), authenticated.
* :mod:`~teleweld.service._telemetry` -- :class:`CycleReporter` (journal and ``telemetry``)
  and :class:`TelemetrySender` (never blocks).
* :mod:`~teleweld.service._loop` -- :class:`Service`: receive → :class:`~teleweld.cell.CellCycle`
  → reply → telemetry, once per ``<Rob>`` packet.
* :mod:`~teleweld.service._safety` -- what a configuration must not do: keys, non-loopback
  bindings without one, two roles on a port, limits above the robot's own, oversize files.
* :mod:`~teleweld.service._posesim` -- a synthetic welder streamed as ``pose`` datagrams.
* :mod:`~teleweld.service._process` -- service, robot simulator and pose simulator as
  processes (:func:`run_cell`, :class:`Cell`).

The messages themselves are :mod:`teleweld.wire`.
"""

from teleweld.service._config import (
    BUILT_IN,
    MAX_CONFIG_BYTES,
    AuthConfig,
    ConfigError,
    LinkConfig,
    LogConfig,
    MappingConfig,
    ProcessConfig,
    RobotLimits,
    RsiSettings,
    ServiceConfig,
    cell_settings,
    correction_ramp,
    describe_config,
    example_config_path,
    load_config,
    parse_config,
)
from teleweld.service._inputs import InputSockets
from teleweld.service._loop import LatencyStats, Service, ServiceSummary, run_service, warm_up
from teleweld.service._pageinput import PageInput
from teleweld.service._posesim import PoseSimResult, PoseSimulator
from teleweld.service._process import Cell, CellError, CellResult, ServiceProcess, run_cell
from teleweld.service._rsilink import RsiLink
from teleweld.service._telemetry import CycleReporter, TelemetrySender

__all__ = [
    "BUILT_IN",
    "MAX_CONFIG_BYTES",
    "AuthConfig",
    "Cell",
    "CellError",
    "CellResult",
    "ConfigError",
    "CycleReporter",
    "InputSockets",
    "LatencyStats",
    "LinkConfig",
    "LogConfig",
    "MappingConfig",
    "PageInput",
    "PoseSimResult",
    "PoseSimulator",
    "ProcessConfig",
    "RobotLimits",
    "RsiLink",
    "RsiSettings",
    "Service",
    "ServiceConfig",
    "ServiceProcess",
    "ServiceSummary",
    "TelemetrySender",
    "cell_settings",
    "correction_ramp",
    "describe_config",
    "example_config_path",
    "load_config",
    "parse_config",
    "run_cell",
    "run_service",
    "warm_up",
]

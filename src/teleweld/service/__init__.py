"""The real-time service of the cell (``teleweld serve``), its pose source and the whole cell.

* :mod:`~teleweld.service._config` -- the TOML configuration into frozen dataclasses.
* :mod:`~teleweld.service._safety` -- what a configuration must not do: keys, non-loopback
  bindings without one, two roles on a port, limits above the robot's own, oversize files.
* :mod:`~teleweld.service._messages` -- the ``pose`` and ``footswitch`` datagrams
  (``docs/wire-formats.md``).
* :mod:`~teleweld.service._telemetry` -- the per-cycle ``telemetry`` datagram, sent without
  blocking.
* :mod:`~teleweld.service._loop` -- the 4 ms loop: the robot is the clock; filter, controller
  and RSI reply once per ``<Rob>`` packet; watchdog and counters.
* :mod:`~teleweld.service._posesim` -- a synthetic welder streamed as ``pose`` datagrams.
* :mod:`~teleweld.service._process` -- service, robot simulator and pose simulator as
  processes (:func:`run_cell`, :class:`Cell`).
"""

from teleweld.service._config import (
    BUILT_IN,
    MAX_CONFIG_BYTES,
    AuthConfig,
    ConfigError,
    LinkConfig,
    MappingConfig,
    ProcessConfig,
    RobotLimits,
    RsiSettings,
    ServiceConfig,
    describe_config,
    example_config_path,
    load_config,
    parse_config,
)
from teleweld.service._loop import FrameClock, LatencyStats, Service, ServiceSummary, run_service
from teleweld.service._messages import (
    MAX_DATAGRAM,
    MESSAGE_REASONS,
    WIRE_VERSION,
    MessageError,
    decode_footswitch,
    decode_pose,
    encode_footswitch,
    encode_pose,
)
from teleweld.service._posesim import PoseSimResult, PoseSimulator
from teleweld.service._process import Cell, CellError, CellResult, ServiceProcess, run_cell
from teleweld.service._telemetry import TelemetryEncoder, TelemetrySender, jsonable

__all__ = [
    "BUILT_IN",
    "MAX_CONFIG_BYTES",
    "MAX_DATAGRAM",
    "MESSAGE_REASONS",
    "WIRE_VERSION",
    "AuthConfig",
    "Cell",
    "CellError",
    "CellResult",
    "ConfigError",
    "FrameClock",
    "LatencyStats",
    "LinkConfig",
    "MappingConfig",
    "MessageError",
    "PoseSimResult",
    "PoseSimulator",
    "ProcessConfig",
    "RobotLimits",
    "RsiSettings",
    "Service",
    "ServiceConfig",
    "ServiceProcess",
    "ServiceSummary",
    "TelemetryEncoder",
    "TelemetrySender",
    "decode_footswitch",
    "decode_pose",
    "describe_config",
    "encode_footswitch",
    "encode_pose",
    "example_config_path",
    "jsonable",
    "load_config",
    "parse_config",
    "run_cell",
    "run_service",
]

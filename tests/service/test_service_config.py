"""Configuration, wire messages and the telemetry encoder: no sockets, no processes."""

import dataclasses
import json
import math
import re
import tomllib

import pytest
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.control import ControllerParams, InputBox, MotionLimits
from teleweld.extrapolation import ExtrapolationParams
from teleweld.filtering import FilterParams
from teleweld.robot import ToolFrame
from teleweld.service import (
    AuthConfig,
    ConfigError,
    LinkConfig,
    LogConfig,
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
from teleweld.wire import (
    MESSAGE_REASONS,
    MessageError,
    TelemetryEncoder,
    decode_footswitch,
    decode_pose,
    encode_footswitch,
    encode_pose,
)

runner = CliRunner()

SECTIONS = {
    "link": LinkConfig,
    "rsi": RsiSettings,
    "mapping": MappingConfig,
    "process": ProcessConfig,
    "filter": FilterParams,
    "extrapolation": ExtrapolationParams,
    "controller": ControllerParams,
    "limits": MotionLimits,
    "box": InputBox,
    "auth": AuthConfig,
    "robot": RobotLimits,
    "log": LogConfig,
}
NESTED = {"extrapolation", "limits"}

# One bad value per section, and the key the error must name.
BAD_VALUES = {
    "link": ("watchdog_timeout_s", -1.0),
    "rsi": ("mode", "sideways"),
    "mapping": ("angles", "upside-down"),
    "process": ("realtime_priority", 500),
    "filter": ("max_dropout_s", 0.0),
    "extrapolation": ("support_points", 1),
    "controller": ("method", "guess"),
    "limits": ("max_speed_mm_s", -5.0),
    "box": ("warning_margin_mm", 1000.0),
    "auth": ("key_env", "not a name"),
    "robot": ("max_speed_mm_s", 0.0),
    "log": ("queue_capacity", 3),
}


def section_keys(name):
    return [
        f.name
        for f in dataclasses.fields(SECTIONS[name])
        if not (name == "controller" and f.name in NESTED)
    ]


def test_example_config_lists_every_key_at_its_default():
    table = tomllib.loads(example_config_path().read_text(encoding="utf-8"))
    assert set(table) == set(SECTIONS)
    for name in SECTIONS:
        keys = [k for k in table[name] if not (name == "robot" and k == "tool")]
        assert sorted(keys) == sorted(section_keys(name)), name
    # [robot.tool], the torch's TCP, is a sub-table of [robot]: every ToolFrame field, at 0
    assert sorted(table["robot"]["tool"]) == sorted(f.name for f in dataclasses.fields(ToolFrame))
    assert set(table["robot"]["tool"].values()) == {0.0}
    config = load_config(example_config_path())
    assert config == ServiceConfig()
    defaults = ServiceConfig()
    # The file's values are the dataclasses' own defaults (the service's one deviation:
    # the fit runs in a worker process).
    assert table["filter"] == dataclasses.asdict(FilterParams()) | {
        k: list(v) for k, v in dataclasses.asdict(FilterParams()).items() if isinstance(v, tuple)
    }
    for key, value in table["extrapolation"].items():
        assert getattr(ExtrapolationParams(), key) == value
    for key, value in table["limits"].items():
        default = getattr(MotionLimits(), key)
        assert (list(default) if isinstance(default, tuple) else default) == value
    assert defaults.controller.fit_worker == "process"


def test_empty_config_is_the_defaults():
    assert parse_config("") == ServiceConfig()


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_unknown_key_names_key_and_section(section):
    with pytest.raises(ConfigError, match=rf"\[{section}\] unknown key 'no_such_key'"):
        parse_config({section: {"no_such_key": 1}})


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_bad_value_names_key_and_section(section):
    key, value = BAD_VALUES[section]
    with pytest.raises(ConfigError) as info:
        parse_config({section: {key: value}})
    message = str(info.value)
    assert f"[{section}]" in message and key in message


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_wrong_type_names_key_and_section(section):
    key = next(k for k in section_keys(section) if k not in ("values", "start_pose"))
    with pytest.raises(ConfigError, match=rf"\[{section}\] {key}"):
        parse_config({section: {key: {"nested": "table"}}})


def test_unknown_section_and_bad_toml():
    with pytest.raises(ConfigError, match=r"unknown section \[robots\]"):
        parse_config({"robots": {}})
    # a key written above every section header is no section
    with pytest.raises(ConfigError, match=r"unknown key 'method' outside any section"):
        parse_config('method = "paper"\n[link]\n')
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_config("[link\nrsi_port = 1")


def test_cross_checks():
    with pytest.raises(ConfigError, match=r"\[filter\] cycle_time_s .* must equal"):
        parse_config({"filter": {"cycle_time_s": 0.008}})
    with pytest.raises(ConfigError, match=r"\[rsi\] config"):
        parse_config({"rsi": {"config": "/no/such/RSI_EthernetConfig.xml"}})
    with pytest.raises(ConfigError, match=r"\[rsi\] .*not in the RECEIVE list"):
        parse_config({"rsi": {"values": {"NoSuchTag": 1}}})
    with pytest.raises(ConfigError, match=r"\[rsi\] correction_total must have 6 values"):
        parse_config({"rsi": {"correction_total": [1.0, 2.0]}})


def test_values_reach_their_dataclasses(tmp_path):
    rsi_xml = tmp_path / "robot.xml"
    rsi_xml.write_text(
        (example_config_path().parent.parent.parent / "robot" / "data" / "RSI_EthernetConfig.xml")
        .read_text(encoding="utf-8")
        .replace("<SENTYPE>Teleweld</SENTYPE>", "<SENTYPE>Cell7</SENTYPE>"),
        encoding="utf-8",
    )
    path = tmp_path / "cell.toml"
    path.write_text(
        '[rsi]\nconfig = "robot.xml"\ncorrection_total = 50\nvalues = { DiO = 3 }\n'
        "[extrapolation]\nfit_window_s = 7.5\n[limits]\nworkspace_max = [1, 2, 3]\n"
        "[process]\ncpu_affinity = [0]\n[robot]\ncorrection_limit_deg = 50.0\n",
        encoding="utf-8",
    )
    config = load_config(path)
    assert config.rsi.load().sentype == "Cell7"  # relative to the TOML file
    assert config.rsi.correction_total == (50.0,) * 6
    assert dict(config.rsi.values) == {"DiO": 3}
    assert config.controller.extrapolation.fit_window_s == 7.5
    assert config.controller.limits.workspace_max == (1.0, 2.0, 3.0)
    assert config.process.cpu_affinity == (0,)


def test_serve_check_on_the_example_exits_0():
    result = runner.invoke(app, ["serve", "--check", "--config", str(example_config_path())])
    assert result.exit_code == 0, result.output
    assert "49152" in result.output and "teleweld" in result.output
    assert "RSI reply elements defaulted: DEF_EStr" in result.output
    default = runner.invoke(app, ["serve", "--check"])
    assert default.exit_code == 0


def test_checking_a_config_warns_nothing_the_check_itself_says(caplog):
    """serve printed "RSI reply: no value from teleweld for DEF_EStr…" three times at every
    start (parse, describe, link), session --config and robot-sim --cell-config twice."""
    import logging

    from teleweld.robot import RsiResponder, find_correction

    with caplog.at_level(logging.WARNING, logger="teleweld.robot._rsi"):
        config = load_config(example_config_path())
        lines = describe_config(config)
        assert [r.getMessage() for r in caplog.records] == []
        rsi_config = config.rsi.load()  # the link the service opens still says it, once
        RsiResponder(rsi_config, limits=config.rsi.limits, correction=find_correction(rsi_config))
    assert any(line.startswith("RSI reply elements defaulted: DEF_EStr") for line in lines)
    assert [r.getMessage()[:38] for r in caplog.records] == [
        "RSI reply: no value from teleweld for "
    ]


def test_serve_check_bad_config_prints_one_error_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[filter]\nmax_dropuot_s = 0.2\n", encoding="utf-8")
    result = runner.invoke(app, ["serve", "--check", "--config", str(path)])
    assert result.exit_code == 2
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "[filter]" in errors[0] and "max_dropuot_s" in errors[0]


def test_serve_check_refuses_a_host_the_service_could_not_bind(tmp_path):
    """``.invalid`` never resolves (RFC 6761); --check said "configuration OK" for it, and
    serve then failed with "is another service running?"."""
    path = tmp_path / "host.toml"
    path.write_text('[link]\nrsi_host = "robot-nic.invalid"\n', encoding="utf-8")
    result = runner.invoke(app, ["serve", "--check", "--config", str(path)])
    assert result.exit_code == 2
    assert "configuration OK" not in result.output
    assert f"{path}: [link] rsi_host 'robot-nic.invalid' does not resolve" in result.output
    run = runner.invoke(app, ["serve", "--config", str(path), "--duration", "1"])
    assert run.exit_code == 2
    assert "another service running" not in run.output and "spelled right" in run.output


# -- wire messages ---------------------------------------------------------------------------


def test_pose_round_trip_and_footswitch_round_trip():
    pose = (150.0, -2.5, 30.25, 0.5, 15.0, -0.125)
    message = decode_pose(encode_pose(12, 3.5, pose))
    assert (message.seq, message.t, message.pose) == (12, 3.5, pose)
    assert decode_pose(b'{"v":1,"type":"pose","seq":0,"t":0,"pose":[1,2,3,4,5,6]}').pose == (
        1.0,
        2.0,
        3.0,
        4.0,
        5.0,
        6.0,
    )
    press = decode_footswitch(encode_footswitch(7, "gui"))
    assert (press.source, press.seq) == ("gui", 7)


BAD_POSES = {
    "oversize": b'{"v":1,"type":"pose","pad":"' + b"x" * 2100 + b'"}',
    "encoding": b'{"v":1,"type":"pose","source":"\xff"}',
    "json": b'{"v":1,"type":"pose",',
    "not-object": b"[1, 2, 3]",
    "version": b'{"v":2,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5,6]}',
    "type": b'{"v":1,"type":"footswitch","seq":1,"source":"gui"}',
    "field": b'{"v":1,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5]}',
}


@pytest.mark.parametrize("reason", sorted(BAD_POSES))
def test_bad_pose_datagrams_have_their_reason(reason):
    with pytest.raises(MessageError) as info:
        decode_pose(BAD_POSES[reason])
    assert info.value.reason == reason
    assert reason in MESSAGE_REASONS


@pytest.mark.parametrize(
    "data",
    [
        b'{"v":1,"type":"pose","seq":-1,"t":0,"pose":[1,2,3,4,5,6]}',
        b'{"v":1,"type":"pose","seq":1.5,"t":0,"pose":[1,2,3,4,5,6]}',
        b'{"v":1,"type":"pose","seq":1,"t":NaN,"pose":[1,2,3,4,5,6]}',
        b'{"v":1,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5,Infinity]}',
        b'{"v":1,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5,"6"]}',
        b'{"v":1,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5,true]}',
        b'{"v":1,"type":"pose","seq":1,"pose":[1,2,3,4,5,6]}',
        b'{"v":true,"type":"pose","seq":1,"t":0,"pose":[1,2,3,4,5,6]}',
    ],
)
def test_pose_fields_are_checked(data):
    with pytest.raises(MessageError):
        decode_pose(data)


@pytest.mark.parametrize(
    "data",
    [
        b'{"v":1,"type":"footswitch","seq":7}',
        b'{"v":1,"type":"footswitch","seq":7,"source":""}',
        b'{"v":1,"type":"footswitch","seq":"7","source":"gui"}',
        b'{"v":1,"type":"footswitch","source":"gui"}',
    ],
)
def test_footswitch_fields_are_checked(data):
    with pytest.raises(MessageError, match="field"):
        decode_footswitch(data)


# -- telemetry -------------------------------------------------------------------------------


def encode_one(encoder, **overrides):
    args = {
        "cycle": 5000,
        "t": 20.0,
        "state": "tracking",
        "hand": [150.0, 1.0, 2.0, 0.0, 15.0, 0.0],
        "command": [445.0, 1.0, 892.0, 180.0, 0.0, 180.0],
        "margin_mm": 42.0,
        "near_edge": False,
        "packets": 5000,
        "late": 0,
        "malformed": 0,
        "watchdog": False,
    }
    args.update(overrides)
    return encoder.encode(**args)


def test_telemetry_has_the_documented_fields():
    box = InputBox()
    message = json.loads(encode_one(TelemetryEncoder(box)))
    assert set(message) == {
        "v", "type", "cycle", "t", "state", "phase", "hand", "command", "margin_mm",
        "near_edge", "box", "events", "alarms", "link",
    }  # fmt: skip
    assert message["v"] == 1 and message["type"] == "telemetry"
    assert message["box"] == {"center": [150.0, 0.0, 0.0], "size": [300.0, 527.0, 296.0],
                              "warning_margin_mm": 30.0}  # fmt: skip
    assert message["link"] == {"packets": 5000, "late": 0, "malformed": 0, "watchdog": False}
    lost = json.loads(encode_one(TelemetryEncoder(box), hand=None, margin_mm=None))
    assert lost["hand"] is None and lost["margin_mm"] is None


def test_telemetry_never_exceeds_2048_bytes_and_loses_no_event():
    encoder = TelemetryEncoder(InputBox())
    for i in range(40):
        encoder.add_event(i * 0.004, "fit", f"event {i}", {"period_s": math.nan, "i": i})
    encoder.add_event(1.0, "fit", "huge", {"blob": "x" * 5000})
    encoder.add_alarm(1.0, "watchdog", "pose source silent")
    seen, alarms, sizes = [], [], []
    for cycle in range(100):
        data = encode_one(encoder, cycle=cycle)
        sizes.append(len(data))
        message = json.loads(data)
        seen += [e["message"] for e in message["events"]]
        alarms += message["alarms"]
    assert max(sizes) <= 2048
    assert seen == [f"event {i}" for i in range(40)] + ["huge"]
    assert [a["kind"] for a in alarms] == ["watchdog"]
    assert encoder.pending == 0 and encoder.truncated == 1


def test_port_and_host_rules():
    with pytest.raises(ConfigError, match=r"\[link\] telemetry_port"):
        parse_config({"link": {"telemetry_port": 0}})
    assert parse_config({"link": {"rsi_port": 0}}).link.rsi_port == 0
    with pytest.raises(ConfigError, match=re.escape("[link] rsi_port")):
        parse_config({"link": {"rsi_port": 70000}})


# -- the two commands, bad input and a short real run ----------------------------------------


def test_serve_runs_for_its_duration_and_prints_the_summary(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text(
        "[link]\nrsi_port = 0\npose_port = 0\nfootswitch_port = 0\ntelemetry = false\n"
        '[extrapolation]\nfit_window_s = 2.0\n[controller]\nfit_worker = "thread"\n',
        encoding="utf-8",
    )
    summary = tmp_path / "summary.json"
    result = runner.invoke(
        app,
        ["serve", "--config", str(path), "--duration", "0.3", "--summary-json", str(summary)],
    )
    assert result.exit_code == 0, result.output
    assert "stopped: duration" in result.output
    assert "reply latency" in result.output and "per-cycle compute" in result.output

    def no_constant(name):
        raise AssertionError(f"{name} is not JSON (RFC 8259)")

    data = json.loads(summary.read_text(encoding="utf-8"), parse_constant=no_constant)
    assert data["packets"] == 0 and data["stop_reason"] == "duration"
    assert data["compute"]["p99_us"] is None  # no cycle ran: nothing measured, not NaN


def test_serve_and_pose_sim_refuse_bad_input():
    assert runner.invoke(app, ["serve", "--duration", "-1"]).exit_code == 2
    bad = runner.invoke(app, ["pose-sim", "--duration", "2", "--press", "5"])
    assert bad.exit_code == 2 and "--press 5" in bad.output
    bad = runner.invoke(app, ["pose-sim", "--pattern", "spiral", "--duration", "1"])
    assert bad.exit_code == 2 and "pattern must be one of" in bad.output


def test_absolute_mode_needs_a_robot_that_reports_its_late_replies(tmp_path):
    # the example configuration without its DEF_Delay line: a restarted service could not
    # tell this robot still running its old correction from a fresh one
    example = example_config_path().parent.parent.parent / "robot" / "data"
    text = (example / "RSI_EthernetConfig.xml").read_text(encoding="utf-8")
    line = '<ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />'
    assert line in text
    rsi_xml = tmp_path / "no_delay.xml"
    rsi_xml.write_text(text.replace(line, ""), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[rsi\] config: .*no_delay.xml sends no <Delay>"):
        parse_config({"rsi": {"config": str(rsi_xml)}})
    # accepted in relative mode (a restart sends no change) or when the risk is accepted
    assert parse_config({"rsi": {"config": str(rsi_xml), "mode": "relative"}}).rsi.mode
    allowed = parse_config({"rsi": {"config": str(rsi_xml), "allow_no_delay": True}})
    assert allowed.rsi.allow_no_delay is True
    with pytest.raises(ConfigError, match=r"\[rsi\] allow_no_delay must be true or false"):
        parse_config({"rsi": {"allow_no_delay": "yes"}})
    lines = "\n".join(describe_config(allowed))
    assert "sends no <Delay> (allow_no_delay = true)" in lines and "jumps the robot" in lines
    assert "sends no <Delay>" not in "\n".join(describe_config(parse_config({})))

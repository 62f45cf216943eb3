"""<Sen> replies built from the robot's RSI_EthernetConfig.xml, checked with ElementTree."""

import logging
import xml.etree.ElementTree as ET
from decimal import Decimal
from importlib import resources

import numpy as np
import pytest

from teleweld.robot import (
    CorrectionLimits,
    RsiConfigError,
    RsiResponder,
    SenReplyBuilder,
    default_rsi_config,
    parse_robot_packet,
    parse_rsi_config,
    read_rsi_config,
)

CONFIG_BYTES = resources.files("teleweld.robot").joinpath("data/RSI_EthernetConfig.xml")


def receive_list_from_file():
    """The RECEIVE elements as ElementTree reads the shipped file: (tag, type)."""
    root = ET.fromstring(CONFIG_BYTES.read_bytes())
    return [(e.get("TAG"), e.get("TYPE")) for e in root.find("RECEIVE").iter("ELEMENT")]


def wire_value(reply_root, tag):
    """Where a RECEIVE tag lands in a reply: RKorr.X -> <RKorr X>, DEF_EStr -> <EStr>, DiO."""
    name = tag.removeprefix("DEF_")
    if "." in name:
        element, attribute = name.split(".")
        node = reply_root.find(element)
        assert node is not None, f"reply lacks <{element}>"
        return node.get(attribute)
    node = reply_root.find(name)
    assert node is not None, f"reply lacks <{name}>"
    return node.text or ""


def packet(ipoc_text="4208149080"):
    return parse_robot_packet(f'<Rob Type="KUKA"><IPOC>{ipoc_text}</IPOC></Rob>'.encode())


def test_shipped_config_matches_kuka_layout():
    config = default_rsi_config()
    assert config.sentype == "Teleweld"
    assert config.port == 49152 and not config.onlysend
    assert [e.tag for e in config.send][:5] == [
        "DEF_RIst",
        "DEF_RSol",
        "DEF_AIPos",
        "DEF_ASPos",
        "DEF_Delay",
    ]
    assert [(e.tag, e.type) for e in config.receive] == receive_list_from_file()
    assert config.receive_element("RKorr.X").holdon
    assert config.receive_element("RKorr.X").index == 1
    assert config.receive_element("DEF_EStr").index is None
    layout = {w.name: w.attributes for w in config.send_layout()}
    assert layout["RIst"] == ("X", "Y", "Z", "A", "B", "C")
    assert layout["AIPos"] == ("A1", "A2", "A3", "A4", "A5", "A6")
    assert layout["Delay"] == ("D",)
    assert layout["Tech"] == tuple(f"C1{i}" for i in range(1, 11))
    assert layout["DiL"] is None
    assert layout["Digout"] == ("o1", "o2", "o3")


def test_ipoc_echoed_byte_for_byte():
    builder = SenReplyBuilder(default_rsi_config())
    for text in ["0", "4208149080", "000123", "18446744073709551615"]:
        reply = builder.build(packet(text).ipoc_text, [0.0] * 6)
        assert reply.count(b"<IPOC>") == 1
        assert b"<IPOC>" + text.encode() + b"</IPOC>" in reply
        assert ET.fromstring(reply).find("IPOC").text == text


def test_every_receive_element_present_with_value_or_default(caplog):
    correction = [1.25, -2.5, 0.0001, 4.9999, -5.0, 0.5]
    with caplog.at_level(logging.WARNING, logger="teleweld.robot"):
        builder = SenReplyBuilder(default_rsi_config(), values={"DiO": 5})
    reply = ET.fromstring(builder.build("16", correction))
    assert reply.tag == "Sen" and reply.get("Type") == "Teleweld"
    expected = {f"RKorr.{a}": v for a, v in zip("XYZABC", correction, strict=True)}
    for tag, kind in receive_list_from_file():
        text = wire_value(reply, tag)
        if tag in expected:
            assert Decimal(text) == Decimal(str(expected[tag]))
            assert len(text.split(".")[1]) == 4  # fixed precision
        elif tag == "DiO":
            assert text == "5"
        elif kind == "STRING":
            assert text == ""
        else:
            assert float(text) == 0.0
    # one start-up warning naming the defaulted tags, not the given or corrected ones
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    assert "DEF_EStr" in warnings[0] and "Tech.T21" in warnings[0]
    assert "DiO" not in warnings[0] and "RKorr" not in warnings[0]


def test_string_values_are_escaped():
    builder = SenReplyBuilder(default_rsi_config(), values={"DEF_EStr": 'a<b & "c"'})
    reply = ET.fromstring(builder.build("1", [0.0] * 6))
    assert reply.find("EStr").text == 'a<b & "c"'


CUSTOM = b"""<ROOT>
  <CONFIG><SENTYPE>ImFree</SENTYPE><ONLYSEND>FALSE</ONLYSEND></CONFIG>
  <!-- comments are allowed in the config -->
  <SEND><ELEMENTS><ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL"/></ELEMENTS></SEND>
  <RECEIVE><ELEMENTS>
    <ELEMENT TAG="Stop" TYPE="BOOL" INDX="1" HOLDON="0"/>
    <ELEMENT TAG="RKorr.C" TYPE="DOUBLE" INDX="2"/>
    <ELEMENT TAG="RKorr.A" TYPE="DOUBLE" INDX="3"/>
    <ELEMENT TAG="RKorr.B" TYPE="DOUBLE" INDX="4"/>
    <ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="5"/>
    <ELEMENT TAG="RKorr.Y" TYPE="DOUBLE" INDX="6"/>
    <ELEMENT TAG="RKorr.Z" TYPE="DOUBLE" INDX="7"/>
    <ELEMENT TAG="Count" TYPE="LONG" INDX="8"/>
  </ELEMENTS></RECEIVE>
</ROOT>"""


def test_config_order_and_dynamic_values():
    config = parse_rsi_config(CUSTOM, source="custom")
    builder = SenReplyBuilder(config, dynamic=["Stop", "Count"], precision=3)
    reply = builder.build("8", [1, 2, 3, 4, 5, 6], dynamic=[True, 42])
    root = ET.fromstring(reply)
    assert root.get("Type") == "ImFree"
    assert [child.tag for child in root] == ["Stop", "RKorr", "Count", "IPOC"]
    rkorr = root.find("RKorr")
    assert list(rkorr.attrib) == ["C", "A", "B", "X", "Y", "Z"]  # config order
    assert {k: float(v) for k, v in rkorr.attrib.items()} == dict(
        X=1.0, Y=2.0, Z=3.0, A=4.0, B=5.0, C=6.0
    )
    assert rkorr.get("X") == "1.000"
    assert root.find("Stop").text == "1" and root.find("Count").text == "42"
    with pytest.raises(ValueError, match="dynamic must have 2 values"):
        builder.build("8", [0] * 6)


def test_reply_refuses_nan_and_bad_ipoc():
    builder = SenReplyBuilder(default_rsi_config())
    with pytest.raises(ValueError, match="finite"):
        builder.build("1", [0, 0, float("nan"), 0, 0, 0])
    with pytest.raises(ValueError, match="ipoc_text"):
        builder.build("1</IPOC>", [0] * 6)


def exact(reply, axis):
    return Decimal(ET.fromstring(reply).find("RKorr").get(axis))


def test_absolute_and_relative_modes():
    rng = np.random.default_rng(7)
    commands = np.cumsum(rng.normal(0.0, 0.4, size=(200, 6)), axis=0)
    limits = CorrectionLimits(total=3.0, step=0.5)
    absolute = RsiResponder(limits=limits, mode="absolute")
    relative = RsiResponder(limits=limits, mode="relative")
    summed = [Decimal(0)] * 6
    for k, command in enumerate(commands):
        p = packet(str(4 * k))
        a = absolute.respond(p, command)
        r = relative.respond(p, command)
        # the two limiters see the same commands, so their totals agree
        assert absolute.last.offset == relative.last.offset
        for i, axis in enumerate("XYZABC"):
            total = Decimal(f"{absolute.last.offset[i]:.4f}")
            assert exact(a, axis) == total  # absolute: the total offset itself
            summed[i] += exact(r, axis)
            assert summed[i] == total  # relative: increments that add up to it
            assert abs(exact(r, axis)) <= Decimal("0.5")


def test_config_errors_name_the_problem(tmp_path):
    with pytest.raises(RsiConfigError, match=r"RKorr\.X"):
        SenReplyBuilder(parse_rsi_config(CUSTOM.replace(b'TAG="RKorr.X"', b'TAG="AK.A1"')))
    bomb = b'<!DOCTYPE x [<!ENTITY a "a">]>' + CUSTOM
    with pytest.raises(RsiConfigError, match="DOCTYPE"):
        parse_rsi_config(bomb)
    with pytest.raises(RsiConfigError, match="TYPE 'FLOAT'"):
        parse_rsi_config(CUSTOM.replace(b'TYPE="LONG"', b'TYPE="FLOAT"'))
    with pytest.raises(RsiConfigError, match="INDX '99'"):
        parse_rsi_config(CUSTOM.replace(b'INDX="8"', b'INDX="99"'))
    with pytest.raises(RsiConfigError, match="twice"):
        parse_rsi_config(CUSTOM.replace(b'TAG="RKorr.Y"', b'TAG="RKorr.X"'))
    with pytest.raises(RsiConfigError, match="SENTYPE"):
        parse_rsi_config(CUSTOM.replace(b"<SENTYPE>ImFree</SENTYPE>", b""))
    with pytest.raises(RsiConfigError, match="not well-formed"):
        parse_rsi_config(CUSTOM[:-30])
    with pytest.raises(RsiConfigError, match="no such file"):
        read_rsi_config(tmp_path / "missing.xml")
    with pytest.raises(ValueError, match="not in the RECEIVE list"):
        SenReplyBuilder(default_rsi_config(), values={"Nope": 1})
    with pytest.raises(ValueError, match="LONG"):
        SenReplyBuilder(default_rsi_config(), values={"DiO": 1.5})

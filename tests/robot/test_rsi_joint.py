"""Joint-space correction (``AK A1..A6``): config detection, replies, and sessions with peers
that speak like ROS-Industrial's ``kuka_rsi_simulator`` and FZI's ``kuka_rsi_driver`` simulator.

The two peers here are written from the packet formats those simulators use (ROS-I: a
``<Rob TYPE="KUKA">`` with RIst, RSol, AIPos, ASPos, Delay and IPOC advancing by 4, reading
``<AK>`` from the reply and moving to start + AK; FZI: ``<Rob TYPE="<SENTYPE>">`` laid out by
its config with GearTorque, ProgStatus and OvPro, IPOC advancing by 1, taking AK's
attributes as the new AIPos). They use only the standard library's XML, not teleweld's parser.
"""

import math
import socket
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from teleweld.robot import (
    CorrectionLimits,
    JointCorrector,
    RobotKinematics,
    RobotSimulator,
    RsiConfigError,
    RsiReferencePeer,
    SenReplyBuilder,
    default_rsi_config,
    find_correction,
    parse_robot_packet,
    parse_rsi_config,
    read_rsi_config,
)
from teleweld.session import executed_report

DATA = Path(__file__).parent / "data"
AXES = [f"A{i}" for i in range(1, 7)]
HOME = (0.0, -90.0, 90.0, 0.0, 90.0, 0.0)


@pytest.fixture(scope="module")
def rosi():
    return read_rsi_config(DATA / "rosi_ethernet.xml")


@pytest.fixture(scope="module")
def fzi():
    return read_rsi_config(DATA / "fzi_ethernet.xml")


def test_detects_cartesian_and_joint_configs(rosi, fzi):
    cartesian = find_correction(default_rsi_config())
    assert (cartesian.kind, cartesian.element) == ("cartesian", "RKorr")
    assert cartesian.tags == tuple(f"RKorr.{a}" for a in "XYZABC")
    for config in (rosi, fzi):
        joint = find_correction(config)
        assert (joint.kind, joint.element, joint.unit) == ("joint", "AK", "deg")
        assert joint.tags == tuple(f"AK.{a}" for a in AXES)


def _config(receive: str) -> str:
    return (
        "<ROOT><CONFIG><SENTYPE>X</SENTYPE></CONFIG><SEND><ELEMENTS>"
        '<ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL"/></ELEMENTS></SEND>'
        f"<RECEIVE><ELEMENTS>{receive}</ELEMENTS></RECEIVE></ROOT>"
    )


def _elements(name, axes):
    return "".join(
        f'<ELEMENT TAG="{name}.{a}" TYPE="DOUBLE" INDX="{i + 1}"/>' for i, a in enumerate(axes)
    )


@pytest.mark.parametrize(
    ("receive", "message"),
    [
        ('<ELEMENT TAG="DiO" TYPE="LONG" INDX="1"/>', "no correction element"),
        (_elements("AK", AXES[:4]), "AK lacks AK.A5, AK.A6"),
        (_elements("AK", AXES) + _elements("RKorr", "XYZABC"), "more than one"),
    ],
)
def test_unusable_correction_lists_are_named(receive, message):
    config = parse_rsi_config(_config(receive), source="robot.xml")
    with pytest.raises(RsiConfigError, match=message) as info:
        find_correction(config)
    assert str(info.value).startswith("robot.xml: ")


def test_akorr_spelling_is_a_joint_correction():
    config = parse_rsi_config(_config(_elements("AKorr", AXES)))
    assert find_correction(config).element == "AKorr"


def test_joint_reply_lays_out_ak_and_the_other_receive_elements(rosi):
    builder = SenReplyBuilder(rosi, correction=find_correction(rosi))
    reply = ET.fromstring(builder.build("1234", [0.5, -1.25, 0, 0, 0, 2]))
    assert reply.tag == "Sen" and reply.get("Type") == "ImFree"
    assert {k: float(v) for k, v in reply.find("AK").attrib.items()} == {
        "A1": 0.5,
        "A2": -1.25,
        "A3": 0.0,
        "A4": 0.0,
        "A5": 0.0,
        "A6": 2.0,
    }
    assert reply.find("Out") is None  # "01" is no XML attribute name: left out
    assert builder.unsendable == ("Out.01", "Out.02")
    assert reply.find("IPOC").text == "1234"
    assert reply.find("RKorr") is None


def test_cartesian_builder_still_refuses_a_joint_config(rosi):
    with pytest.raises(RsiConfigError, match=r"lacks RKorr\.X"):
        SenReplyBuilder(rosi)


def _rosi_peer(address, cycles, log):
    """ROS-I kuka_rsi_simulator's loop: send state, wait for <AK>, act = start + AK."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    start = np.array(HOME)
    act = start.copy()
    ipoc = 0
    try:
        for _ in range(cycles):
            rob = ET.Element("Rob", {"TYPE": "KUKA"})
            for tag in ("RIst", "RSol"):
                ET.SubElement(rob, tag, {a: "0.0" for a in "XYZABC"})
            for tag in ("AIPos", "ASPos"):
                ET.SubElement(rob, tag, {a: str(v) for a, v in zip(AXES, act, strict=True)})
            ET.SubElement(rob, "Delay", {"D": "0"})
            ET.SubElement(rob, "IPOC").text = str(ipoc)
            sock.sendto(ET.tostring(rob), address)
            data, _ = sock.recvfrom(1024)
            root = ET.fromstring(data)
            ak = root.find("AK").attrib
            log.append((int(root.find("IPOC").text), ipoc))
            act = start + np.array([float(ak[a]) for a in AXES])
            ipoc += 4
    finally:
        sock.close()
    log.append(act)


def test_session_with_a_ros_industrial_simulator_peer(rosi):
    # teleweld's side: ramp A1 by 0.05 deg and A5 by -0.02 deg per cycle (offsets from start).
    def command(packet):
        k = packet.ipoc // 4
        return (0.05 * k, 0.0, 0.0, 0.0, -0.02 * k, 0.0)

    peer = RsiReferencePeer(
        command,
        config=rosi,
        correction=find_correction(rosi),
        limits=CorrectionLimits(total=30.0, step=0.5),
    )
    peer.start(idle_timeout=3.0)
    log = []
    try:
        client = threading.Thread(target=_rosi_peer, args=(peer.address, 100, log))
        client.start()
        client.join(10.0)
    finally:
        peer.close()
    final = log.pop()
    assert len(log) == 100 and all(echo == sent for echo, sent in log)
    # The peer's last state is start + the correction answered to the last packet (k = 99).
    np.testing.assert_allclose(final, np.add(HOME, [4.95, 0, 0, 0, -1.98, 0]), atol=1e-9)
    first = peer.packets[0]
    assert first.aipos == HOME and first.type == "KUKA"


def _fzi_packet(sentype, ipoc, aipos):
    rob = ET.Element("Rob", {"TYPE": sentype})
    for tag in ("RIst", "RSol"):
        ET.SubElement(rob, tag, {a: "0.0" for a in "XYZABC"})
    for tag in ("AIPos", "ASPos"):
        ET.SubElement(rob, tag, {a: str(v) for a, v in zip(AXES, aipos, strict=True)})
    ET.SubElement(rob, "Delay", {"D": "0"})
    ET.SubElement(rob, "GearTorque", {a: "0.0" for a in AXES})
    ET.SubElement(rob, "ProgStatus", {"R": "3"})
    ET.SubElement(rob, "OvPro", {"R": "100.0"})
    ET.SubElement(rob, "IPOC").text = str(ipoc)
    return ET.tostring(rob)


def test_fzi_simulator_packets_parse_and_its_reader_takes_our_ak(fzi):
    packet = parse_robot_packet(_fzi_packet("KukaRsiDriver", 7, HOME))
    assert packet.type == "KukaRsiDriver" and packet.ipoc == 7
    assert packet.aipos == HOME
    assert packet.values["ProgStatus.R"] == "3" and packet.values["GearTorque.A6"] == "0.0"
    builder = SenReplyBuilder(fzi, correction=find_correction(fzi))
    reply = builder.build(packet.ipoc_text, [1, 2, 3, 4, 5, 6])
    # FZI's reader: elements without text are attribute dicts; AK becomes the new AIPos.
    values = {}
    for node in ET.fromstring(reply):
        values[node.tag] = node.attrib if node.text is None else node.text
    assert values["IPOC"] == "7"
    assert [float(values["AK"][a]) for a in AXES] == [1, 2, 3, 4, 5, 6]


def test_fzi_session_ipoc_advancing_by_one(fzi):
    peer = RsiReferencePeer(
        lambda p: (0.01 * p.ipoc,) + (0.0,) * 5,
        config=fzi,
        correction=find_correction(fzi),
        limits=CorrectionLimits(total=10.0, step=0.5),
    )
    peer.start(idle_timeout=3.0)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    aipos = list(HOME)
    try:
        for ipoc in range(20):
            sock.sendto(_fzi_packet("KukaRsiDriver", ipoc, aipos), peer.address)
            root = ET.fromstring(sock.recvfrom(1024)[0])
            assert root.get("Type") == "KukaRsiDriver" and root.find("IPOC").text == str(ipoc)
            aipos = [float(root.find("AK").get(a)) for a in AXES]
    finally:
        sock.close()
        peer.close()
    assert aipos == pytest.approx([0.19, 0, 0, 0, 0, 0])


def test_robot_sim_executes_joint_corrections(rosi):
    def command(packet):
        k = packet.ipoc // 4
        return (0.1 * k, 0.0, -0.05 * k, 0.0, 0.0, 0.0)

    kin = RobotKinematics()
    with RsiReferencePeer(
        command,
        config=rosi,
        correction=find_correction(rosi),
        limits=CorrectionLimits(total=30.0, step=0.5),
    ) as peer:
        peer.start(idle_timeout=3.0)
        sim = RobotSimulator(
            rosi,
            port=peer.address[1],
            duration=0.2,
            correction_limit=30.0,
            kinematics=kin,
            start_joints=(0, -80, 100, 0, 60, 0),
        )
        result = sim.run()
    assert result.stop_reason == "duration" and result.cycles == 50
    assert result.on_time > 0
    # Packet k carries the correction answered to an earlier packet j < k (A1 = 0.1 j), or
    # none yet; late replies only hold it back.
    a1 = result.joints[:, 0]
    for k, value in enumerate(a1):
        j = round(value / 0.1)
        assert value == pytest.approx(0.1 * j, abs=1e-9) and 0 <= j < max(k, 1)
    assert np.all(np.diff(a1) >= -1e-12) and a1[-1] > 0
    np.testing.assert_allclose(result.joints[:, 2] - 100, -0.5 * a1, atol=1e-9)
    # AIPos carries those joint angles, RIst their forward kinematics.
    last = peer.packets[-1]
    np.testing.assert_allclose(last.aipos, result.joints[-1], atol=1e-4)
    np.testing.assert_allclose(last.rist[:3], kin.forward(result.joints[-1])[:3], atol=1e-3)
    # a joint correction commands no Cartesian pose, so none is recorded or compared
    assert result.targets.shape == (50, 6) and np.isnan(result.targets).all()
    report = executed_report(result, 0.004)
    assert report["max_deviation_mm"] is None and report["max_deviation_deg"] is None
    assert report["cycles"] == 50 and report["held_cycles"] == 0


def test_joint_config_without_kinematics_is_refused(rosi):
    with pytest.raises(ValueError, match="joint correction needs the robot's kinematics"):
        RobotSimulator(rosi, duration=0.1)


def test_cartesian_commands_to_a_joint_robot_through_the_joint_corrector(rosi):
    # teleweld's side: a Cartesian path (y 0.2 mm and z -0.1 mm per cycle) sent as AK.
    kin = RobotKinematics()
    corrector = {}

    def command(packet):
        if "c" not in corrector:
            corrector["c"] = JointCorrector(kin, packet.aipos)
        k = packet.ipoc // 4
        return corrector["c"].update((0.0, 0.2 * k, -0.1 * k, 0.0, 0.0, 0.0))

    with RsiReferencePeer(
        command,
        config=rosi,
        correction=find_correction(rosi),
        limits=CorrectionLimits(total=30.0, step=0.5),
    ) as peer:
        peer.start(idle_timeout=3.0)
        result = RobotSimulator(
            rosi,
            port=peer.address[1],
            duration=0.2,
            correction_limit=30.0,
            kinematics=kin,
            start_joints=(0, -80, 100, 0, 60, 0),
        ).run()
    assert result.stop_reason == "duration"
    start = result.poses[0]
    moved = result.poses - start
    # Each executed pose is the start plus the Cartesian offset of some answered cycle j.
    j = np.round(moved[:, 1] / 0.2)
    np.testing.assert_allclose(moved[:, 1], 0.2 * j, atol=0.01)
    np.testing.assert_allclose(moved[:, 2], -0.1 * j, atol=0.01)
    np.testing.assert_allclose(moved[:, [0, 3, 4, 5]], 0.0, atol=0.01)
    assert j[-1] > 0 and corrector["c"].stop is None


def test_joint_corrector_holds_at_a_stop():
    kin = RobotKinematics()
    corrector = JointCorrector(kin, (0, -80, 100, 0, 60, 0))
    first = corrector.update((0.0, 1.0, 0.0, 0.0, 0.0, 0.0))
    assert corrector.stop is None and first[0] < 0  # +Y is a negative A1 turn
    held = corrector.update((0.0, 80.0, 0.0, 0.0, 0.0, 0.0))  # 79 mm in one cycle
    assert corrector.stop.reason == "speed" and held == first
    assert corrector.update((math.nan,) * 6) == first

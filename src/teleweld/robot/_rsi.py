"""The KUKA RSI protocol: ``<Rob>`` packets in, ``<Sen>`` replies out. No sockets here.

The robot controller is the UDP client and the clock: every 4 ms it sends ::

    <Rob Type="KUKA">
      <RIst X=".." Y=".." Z=".." A=".." B=".." C=".."/>  <AIPos A1=".." .. A6=".."/>
      <Delay D="0"/>  ...  <IPOC>4208149080</IPOC>
    </Rob>

and expects, within the same cycle, ::

    <Sen Type="ImFree"><EStr/><RKorr X=".." .. C=".."/>  ...  <IPOC>4208149080</IPOC></Sen>

with the elements of the RECEIVE list of its ``RSI_EthernetConfig.xml`` and the IPOC echoed
unchanged. Packets come from the network, so :func:`parse_robot_packet` refuses unsafe input
(too large, any ``<!`` declaration, not UTF-8) before an XML parser sees it. Replies are
formatted from a template prepared once (:class:`SenReplyBuilder`), because this runs every
4 ms. :class:`RsiResponder` puts limiter, correction mode and builder together.
"""

from __future__ import annotations

import logging
import math
import operator
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal
from xml.sax.saxutils import escape, quoteattr

from teleweld.robot._config import (
    CorrectionElement,
    RsiConfig,
    RsiConfigError,
    default_rsi_config,
)
from teleweld.robot._ipocstep import IpocStepGuard
from teleweld.robot._limits import (
    AXES,
    CorrectionLimiter,
    CorrectionLimits,
    CorrectionRamp,
    LimitedCorrection,
)

__all__ = [
    "CORRECTION_TAGS",
    "DEFAULT_MAX_PACKET",
    "JOINT_CORRECTION_TAGS",
    "REASONS",
    "CorrectionMode",
    "RobotPacket",
    "RsiPacketError",
    "RsiResponder",
    "SenReply",
    "SenReplyBuilder",
    "parse_robot_packet",
    "parse_sen_reply",
]

_log = logging.getLogger(__name__)

DEFAULT_MAX_PACKET = 4096
"""Largest packet accepted by default, in bytes (a full KUKA packet is well under 2 kB)."""

CORRECTION_TAGS: tuple[str, ...] = tuple(f"RKorr.{axis}" for axis in AXES)
"""The RECEIVE tags of the Cartesian correction, X Y Z (mm) A B C (deg)."""

JOINT_CORRECTION_TAGS: tuple[str, ...] = tuple(f"AK.A{i}" for i in range(1, 7))
"""The RECEIVE tags of the joint correction, A1..A6 (deg)."""

REASONS: tuple[str, ...] = (
    "oversize",
    "unsafe",
    "encoding",
    "malformed",
    "wrong-root",
    "missing-ipoc",
    "bad-ipoc",
    "bad-value",
)
"""The reason codes of :class:`RsiPacketError`."""

CorrectionMode = Literal["absolute", "relative"]
"""``absolute``: RKorr is the total offset from the start pose (the usual RSI set-up);
``relative``: RKorr is the change since the previous cycle, which the robot adds up."""

_POSE_ELEMENTS = {"rist": "rist", "rsol": "rsol"}
_AXIS_ELEMENTS = {"aipos": "aipos", "aspos": "aspos"}
_AXIS_NAMES = tuple(f"A{i}" for i in range(1, 7))
_MAX_IPOC_DIGITS = 20
_QUOTE = {'"': "&quot;"}
_XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")


class RsiPacketError(ValueError):
    """A packet that was refused, with a machine-readable reason.

    Attributes
    ----------
    reason : str
        One of :data:`REASONS`: ``oversize``, ``unsafe`` (a ``<!`` declaration such as a
        DOCTYPE or entity), ``encoding`` (not UTF-8), ``malformed`` (not well-formed XML),
        ``wrong-root``, ``missing-ipoc``, ``bad-ipoc`` (not a non-negative integer),
        ``bad-value`` (a pose, axis or delay value that is not a finite number, or a pose
        or axis value beyond 1e6 mm or deg).
    """

    def __init__(self, reason: str, message: str):
        self.reason = reason
        super().__init__(f"{reason}: {message}")


@dataclass(frozen=True)
class RobotPacket:
    """One ``<Rob>`` packet from the controller.

    Attributes
    ----------
    type : str
        The ``Type`` attribute (usually ``"KUKA"``), ``""`` if absent.
    ipoc : int
        The interpolation cycle counter.
    ipoc_text : str
        The IPOC exactly as received, to be echoed unchanged.
    rist, rsol : tuple of 6 floats or None
        Actual and commanded Cartesian pose X Y Z (mm) A B C (deg), if sent.
    aipos, aspos : tuple of 6 floats or None
        Actual and commanded axis angles A1..A6 (deg), if sent.
    delay : int or None
        The controller's count of late replies (``<Delay D>``), if sent.
    values : mapping of str to str
        Every value in the packet as text, keyed ``"Element.Attribute"`` for attributes and
        ``"Element"`` for element text (extra elements included).
    """

    type: str
    ipoc: int
    ipoc_text: str
    rist: tuple[float, ...] | None = None
    rsol: tuple[float, ...] | None = None
    aipos: tuple[float, ...] | None = None
    aspos: tuple[float, ...] | None = None
    delay: int | None = None
    values: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class SenReply:
    """One ``<Sen>`` reply, as the robot reads it.

    Attributes
    ----------
    type : str
        The ``Type`` attribute.
    ipoc : int
        The echoed interpolation cycle counter.
    ipoc_text : str
        The IPOC as received.
    values : mapping of str to str
        Every value as text, keyed ``"Element.Attribute"`` or ``"Element"``
        (``"RKorr.X"``, ``"DiO"``, ``"EStr"``).
    """

    type: str
    ipoc: int
    ipoc_text: str
    values: Mapping[str, str]


def _safe_root(data: bytes | bytearray | memoryview, max_size: int) -> ET.Element:
    """Check a packet for size, declarations and encoding, then parse it."""
    if len(data) > max_size:
        raise RsiPacketError("oversize", f"packet is {len(data)} bytes, the limit is {max_size}")
    raw = bytes(data)
    if b"<!" in raw:
        raise RsiPacketError(
            "unsafe", "packet contains '<!' (DOCTYPE, ENTITY, comment or CDATA); refused unparsed"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RsiPacketError(
            "encoding", f"packet is not UTF-8 ({exc.reason} at byte {exc.start})"
        ) from None
    text = text.lstrip("\ufeff \t\r\n")
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise RsiPacketError("malformed", f"packet is not well-formed XML ({exc})") from None


def _root(data: bytes | bytearray | memoryview, max_size: int, tag: str) -> ET.Element:
    """The packet's safe root element, which must be ``<tag>`` (any case)."""
    if max_size < 64:
        raise ValueError(f"max_size must be >= 64 bytes, got {max_size}")
    root = _safe_root(data, max_size)
    if root.tag.lower() != tag.lower():
        raise RsiPacketError("wrong-root", f"root element is <{root.tag}>, expected <{tag}>")
    return root


def _attribute(element: ET.Element, name: str) -> str | None:
    """An attribute looked up without regard to case (``Type``, ``TYPE``, ``type``)."""
    value = element.get(name)
    if value is not None:
        return value
    lowered = name.lower()
    for key, value in element.attrib.items():
        if key.lower() == lowered:
            return value
    return None


def _ipoc(found: list[ET.Element], what: str) -> tuple[int, str]:
    if not found:
        raise RsiPacketError("missing-ipoc", f"{what} has no <IPOC> element")
    if len(found) > 1:
        raise RsiPacketError("malformed", f"{what} has {len(found)} <IPOC> elements")
    text = found[0].text or ""
    digits = text.strip()
    if not (digits.isascii() and digits.isdigit() and len(digits) <= _MAX_IPOC_DIGITS):
        raise RsiPacketError("bad-ipoc", f"<IPOC> is {text!r}; it must be a non-negative integer")
    return int(digits), text


def _finite(text: str | None, where: str) -> float:
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RsiPacketError("bad-value", f"{where} is {text!r}, not a number") from None
    if not math.isfinite(value):
        raise RsiPacketError("bad-value", f"{where} is {text!r}; values must be finite")
    return value


_MAX_AXIS_VALUE = 1e6
"""Largest magnitude of a pose or axis value (mm or deg) a packet may carry: 1 km or
2,800 turns, beyond any robot; a larger finite value (1e20, 1e308) is ``bad-value``, never a
start pose or a command."""


def _six(element: ET.Element, names: Sequence[str]) -> tuple[float, ...]:
    try:
        values = tuple(map(float, _GETTERS[names](element.attrib)))
    except (KeyError, TypeError, ValueError):  # a name in another case, missing, or no number
        return _six_checked(element, names)
    # C-level passes only: a NaN or an infinity makes s - s NaN (so the test fails); with every
    # value finite, min and max bound them all
    s = sum(values)
    if s - s == 0.0 and -_MAX_AXIS_VALUE <= min(values) and max(values) <= _MAX_AXIS_VALUE:
        return values
    return _six_checked(element, names)


def _six_checked(element: ET.Element, names: Sequence[str]) -> tuple[float, ...]:
    """The slow path of :func:`_six`: any case of the names, and the error that names a value."""
    upper = {key.upper(): value for key, value in element.attrib.items()}
    texts = [upper.get(n) for n in names]
    values = tuple(_finite(text, f"<{element.tag}> attribute {name}")
                   for name, text in zip(names, texts, strict=True))  # fmt: skip
    for name, text, value in zip(names, texts, values, strict=True):
        if abs(value) > _MAX_AXIS_VALUE:
            raise RsiPacketError(
                "bad-value",
                f"<{element.tag}> attribute {name} is {text!r}; |value| must be <= "
                f"{_MAX_AXIS_VALUE:g} (mm or deg)",
            )
    return values


_GETTERS = {names: operator.itemgetter(*names) for names in (AXES, _AXIS_NAMES)}


class _PacketValues(Mapping[str, str]):
    """Every value of a packet as text, flattened on first use (most cycles never ask)."""

    __slots__ = ("_flat", "_root")

    def __init__(self, root: ET.Element) -> None:
        self._root = root
        self._flat: dict[str, str] | None = None

    def _get(self) -> dict[str, str]:
        if self._flat is None:
            flat: dict[str, str] = {}
            for child in self._root:
                if child.attrib:
                    for attr, value in child.attrib.items():
                        flat[f"{child.tag}.{attr}"] = value
                elif child.tag.lower() != "ipoc":
                    flat[child.tag] = (child.text or "").strip()
            self._flat = flat
        return self._flat

    def __getitem__(self, key: str) -> str:
        return self._get()[key]

    def __iter__(self):
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __repr__(self) -> str:
        return repr(self._get())


def parse_robot_packet(
    data: bytes | bytearray | memoryview, *, max_size: int = DEFAULT_MAX_PACKET
) -> RobotPacket:
    """Parse a ``<Rob>`` packet from the controller, refusing unsafe input first.

    Before any XML parser sees the bytes, the packet is refused if it is larger than
    ``max_size``, contains ``<!`` anywhere (DOCTYPE, entity declarations -- the "billion
    laughs" bomb --, comments or CDATA, none of which a controller sends), or is not UTF-8.
    Parsing is then tolerant: attribute names in any case (``Type``/``TYPE``), elements in
    any order, unknown elements kept in :attr:`RobotPacket.values`, an XML declaration
    allowed; but an element it reads (``IPOC``, ``RIst``, ``RSol``, ``AIPos``, ``ASPos``,
    ``Delay``, in any case) given twice is ``malformed``: no copy can be trusted.

    Parameters
    ----------
    data : bytes
        The UDP payload.
    max_size : int
        Largest accepted packet in bytes (>= 64).

    Returns
    -------
    RobotPacket
        The packet's values.

    Raises
    ------
    RsiPacketError
        With :attr:`~RsiPacketError.reason` one of :data:`REASONS`.
    """
    root = _root(data, max_size, "Rob")
    fields: dict[str, object] = {}
    found: list[ET.Element] = []
    kinds, lowered = _ROB_KINDS, _ROB_KINDS_LOWER
    for child in root:  # one pass over the root's children, the elements it needs only
        tag = child.tag
        kind = kinds.get(tag) or lowered.get(tag.lower())
        if kind is None:
            continue
        if kind == "ipoc":
            found.append(child)
        elif kind in fields:  # which of two RIst (or Delay) would be the robot's?
            raise RsiPacketError("malformed", f"<Rob> packet has more than one <{tag}> element")
        elif kind == "delay":
            text = _attribute(child, "D")
            delay = _finite(text, "<Delay> attribute D")
            if delay != int(delay) or delay < 0:
                raise RsiPacketError(
                    "bad-value", f"<Delay> attribute D is {text!r}; it must be a count"
                )
            fields["delay"] = int(delay)
        else:
            fields[kind] = _six(child, _AXIS_NAMES if kind[0] == "a" else AXES)
    ipoc, ipoc_text = _ipoc(found, "<Rob> packet")
    kind_attribute = root.get("Type")
    return RobotPacket(
        type=(_attribute(root, "Type") or "") if kind_attribute is None else kind_attribute,
        ipoc=ipoc,
        ipoc_text=ipoc_text,
        values=_PacketValues(root),
        **fields,  # type: ignore[arg-type]
    )


_ROB_KINDS = {
    "RIst": "rist",
    "RSol": "rsol",
    "AIPos": "aipos",
    "ASPos": "aspos",
    "Delay": "delay",
    "IPOC": "ipoc",
}
"""The ``<Rob>`` elements a packet is read for, as KUKA spells them (looked up first)."""
_ROB_KINDS_LOWER = {tag.lower(): kind for tag, kind in _ROB_KINDS.items()}


def parse_sen_reply(
    data: bytes | bytearray | memoryview, *, max_size: int = DEFAULT_MAX_PACKET
) -> SenReply:
    """Parse a ``<Sen>`` reply as the robot would, with the same safety checks.

    Parameters
    ----------
    data : bytes
        The UDP payload.
    max_size : int
        Largest accepted packet in bytes (>= 64).

    Returns
    -------
    SenReply
        The reply's values as text.

    Raises
    ------
    RsiPacketError
        With :attr:`~RsiPacketError.reason` one of :data:`REASONS`.
    """
    root = _root(data, max_size, "Sen")
    ipoc, ipoc_text = _ipoc([c for c in root if c.tag.lower() == "ipoc"], "<Sen> reply")
    values: dict[str, str] = {}
    for child in root:
        if child.tag.lower() == "ipoc":
            continue
        for attr, value in child.attrib.items():
            values[f"{child.tag}.{attr}"] = value
        if not child.attrib:
            values[child.tag] = (child.text or "").strip()
    return SenReply(
        type=_attribute(root, "Type") or "",
        ipoc=ipoc,
        ipoc_text=ipoc_text,
        values=MappingProxyType(values),
    )


def _type_default(kind: str) -> object:
    return {"DOUBLE": 0.0, "LONG": 0, "BOOL": False, "STRING": ""}[kind]


def _format_fixed(tag: str, kind: str, value: object, precision: int) -> str:
    """Format a value of an RSI type as wire text (not yet escaped)."""
    if kind == "STRING":
        return str(value)
    if kind == "BOOL":
        if value in (True, False, 0, 1):
            return "1" if value else "0"
        raise ValueError(f"value for {tag} (BOOL) must be True/False or 0/1, got {value!r}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"value for {tag} ({kind}) must be a number, got {value!r}")
    if kind == "LONG":
        if value != int(value):
            raise ValueError(f"value for {tag} (LONG) must be an integer, got {value!r}")
        return str(int(value))
    if not math.isfinite(value):
        raise ValueError(f"value for {tag} (DOUBLE) must be finite, got {value!r}")
    return f"{float(value) + 0.0:.{precision}f}"


class SenReplyBuilder:
    """Format ``<Sen>`` replies from the RECEIVE list of the robot's config.

    The reply is laid out once, at construction, as a format string: every element of
    the config's RECEIVE list in file order, then ``<IPOC>``. The six correction values
    (``RKorr.X`` .. ``RKorr.C``) and any ``dynamic`` tags are slots filled per cycle;
    every other element gets its value from ``values`` or, failing that, the default of
    its type (0, 0.0, 0 for BOOL, empty string), and those defaulted tags are listed in
    one warning at construction. A tag whose attribute is no XML name (ROS-Industrial's
    ``Out.01``) cannot be sent at all: it is left out (listed in :attr:`unsendable` and a
    warning) and the robot keeps its value if it is HOLDON.

    Parameters
    ----------
    config : RsiConfig
        The robot's configuration; its RECEIVE list must hold the correction's six tags.
    precision : int
        Digits after the decimal point for DOUBLE values (1 to 9).
    values : mapping of str to object, optional
        Fixed values by config tag (``{"DiO": 5, "DEF_EStr": "teleweld"}``).
    dynamic : sequence of str
        Further config tags whose values are given to every :meth:`build` call.
    correction : CorrectionElement, optional
        Which correction the six values of :meth:`build` fill: default the Cartesian
        ``RKorr X Y Z A B C``; :func:`~teleweld.robot.find_correction` of a joint
        configuration gives ``AK A1 .. A6`` (deg), as ROS-Industrial's and FZI's RSI
        set-ups expect.

    Raises
    ------
    RsiConfigError
        If the config lacks a correction tag.
    ValueError
        If a tag in ``values`` or ``dynamic`` is not in the RECEIVE list, or a value does
        not fit its type.
    """

    def __init__(
        self,
        config: RsiConfig,
        *,
        precision: int = 4,
        values: Mapping[str, object] | None = None,
        dynamic: Sequence[str] = (),
        correction: CorrectionElement | None = None,
    ) -> None:
        if not isinstance(precision, int) or not 1 <= precision <= 9:
            raise ValueError(f"precision must be an integer 1..9, got {precision!r}")
        values = dict(values or {})
        receive_tags = {e.tag for e in config.receive}
        correction_tags = CORRECTION_TAGS if correction is None else correction.tags
        missing = [t for t in correction_tags if t not in receive_tags]
        if missing and correction is None:
            raise RsiConfigError(
                f"RECEIVE list lacks {', '.join(missing)}; teleweld sends the Cartesian "
                "correction RKorr X Y Z A B C, add those elements to the robot's config",
                source=config.source,
            )
        if missing and correction is not None:
            raise RsiConfigError(
                f"RECEIVE list lacks {', '.join(missing)} of the {correction.element} correction",
                source=config.source,
            )
        self.correction_tags: tuple[str, ...] = tuple(correction_tags)
        for tag in [*values, *dynamic]:
            if tag not in receive_tags:
                raise ValueError(
                    f"tag {tag!r} is not in the RECEIVE list of the config "
                    f"({', '.join(sorted(receive_tags))})"
                )
            if tag in correction_tags:
                raise ValueError(f"tag {tag!r} is the correction itself; pass it to build()")
        kinds = {e.tag: e.type for e in config.receive}
        self.config = config
        self.precision = precision
        self.dynamic: tuple[str, ...] = tuple(dynamic)
        self._dynamic_kinds = tuple(kinds[t] for t in self.dynamic)
        slot_of = {tag: i for i, tag in enumerate(correction_tags)}
        slot_of.update({tag: 6 + i for i, tag in enumerate(self.dynamic)})
        self._ipoc_slot = 6 + len(self.dynamic)
        defaulted: list[str] = []
        unsendable: list[str] = []

        def fixed(tag: str, kind: str) -> str:
            if tag in values:
                value = values[tag]
            else:
                value = _type_default(kind)
                text = _format_fixed(tag, kind, value, precision)
                defaulted.append(f'{tag}="{text}"' if kind == "STRING" else f"{tag}={text}")
            return _format_fixed(tag, kind, value, precision)

        def brace(text: str) -> str:
            return text.replace("{", "{{").replace("}", "}}")

        pieces = [f"<Sen Type={brace(quoteattr(config.sentype))}>"]
        for wire in config.receive_layout():
            if wire.attributes is None:
                tag, kind = wire.tags[0], wire.types[0]
                if tag in slot_of:
                    body = f"{{{slot_of[tag]}}}"
                else:
                    body = brace(escape(fixed(tag, kind)))
                pieces.append(f"<{wire.name}>{body}</{wire.name}>")
                continue
            parts = []
            for attr, kind, tag in zip(wire.attributes, wire.types, wire.tags, strict=True):
                if not _XML_NAME.fullmatch(attr):
                    unsendable.append(tag)  # e.g. ROS-I's Out.01: no XML attribute name
                    continue
                if tag in correction_tags:
                    parts.append(f'{attr}="{{{slot_of[tag]}:.{precision}f}}"')
                elif tag in slot_of:
                    parts.append(f'{attr}="{{{slot_of[tag]}}}"')
                else:
                    parts.append(f"{attr}={brace(quoteattr(fixed(tag, kind)))}")
            if parts:
                pieces.append(f"<{wire.name} {' '.join(parts)} />")
        pieces.append(f"<IPOC>{{{self._ipoc_slot}}}</IPOC></Sen>")
        self.template: str = "".join(pieces)
        self.defaulted: tuple[str, ...] = tuple(defaulted)
        self.unsendable: tuple[str, ...] = tuple(unsendable)
        if unsendable:
            _log.warning(
                "RSI reply: %s cannot be sent (an XML attribute name cannot start with a "
                "digit); left out of every reply, the robot keeps its HOLDON value",
                ", ".join(unsendable),
            )
        if defaulted:
            _log.warning(
                "RSI reply: no value from teleweld for %s; sending the defaults shown",
                ", ".join(defaulted),
            )

    def build(
        self,
        ipoc_text: str,
        correction: Sequence[float],
        dynamic: Sequence[object] = (),
    ) -> bytes:
        """Format one reply.

        Parameters
        ----------
        ipoc_text : str
            The IPOC exactly as the robot sent it (:attr:`RobotPacket.ipoc_text`).
        correction : sequence of 6 floats
            RKorr X Y Z (mm) A B C (deg), or AK A1..A6 (deg) for a joint correction; finite,
            normally a :class:`CorrectionLimiter` output.
        dynamic : sequence
            One value per tag in ``dynamic``, in that order.

        Returns
        -------
        bytes
            The UTF-8 reply.
        """
        if not ipoc_text.strip().isdigit():
            raise ValueError(f"ipoc_text must be the IPOC digits as received, got {ipoc_text!r}")
        x, y, z, a, b, c = correction
        if not (
            math.isfinite(x)
            and math.isfinite(y)
            and math.isfinite(z)
            and math.isfinite(a)
            and math.isfinite(b)
            and math.isfinite(c)
        ):
            raise ValueError(f"correction must be finite (never sent as NaN), got {correction}")
        if self.dynamic:
            if len(dynamic) != len(self.dynamic):
                raise ValueError(
                    f"dynamic must have {len(self.dynamic)} values ({', '.join(self.dynamic)}), "
                    f"got {len(dynamic)}"
                )
            extra = [
                escape(_format_fixed(tag, kind, value, self.precision), _QUOTE)
                for tag, kind, value in zip(self.dynamic, self._dynamic_kinds, dynamic, strict=True)
            ]
            return self.template.format(
                x + 0.0, y + 0.0, z + 0.0, a + 0.0, b + 0.0, c + 0.0, *extra, ipoc_text
            ).encode()
        return self.template.format(
            x + 0.0, y + 0.0, z + 0.0, a + 0.0, b + 0.0, c + 0.0, ipoc_text
        ).encode()


class RsiResponder:
    """Answer ``<Rob>`` packets: limit the correction, encode it, format the reply.

    This is the whole per-cycle work of the external system, without the socket:
    ``reply = responder.respond(packet, wanted_offset)``.

    Parameters
    ----------
    config : RsiConfig, optional
        The robot's configuration (default :func:`default_rsi_config`).
    limits : CorrectionLimits, optional
        Total and per-cycle limits (default ±5 mm/deg total, 1 mm/deg per cycle).
    ramp : CorrectionRamp, optional
        Speed and change-of-speed limits of the sent corrections (default none); see
        :class:`CorrectionLimiter`.
    mode : {"absolute", "relative"}
        ``absolute`` (default): RKorr carries the total offset from the start pose.
        ``relative``: RKorr carries the change since the last reply; the robot sums them,
        so a reply the robot drops as late is lost for good -- prefer absolute.
    precision : int
        Digits after the decimal point on the wire.
    values : mapping of str to object, optional
        Fixed values for other RECEIVE tags (see :class:`SenReplyBuilder`).
    correction : CorrectionElement, optional
        The correction element (default Cartesian ``RKorr``); for a joint configuration
        (``AK``) the six values of :meth:`respond` and the limits are per joint, in deg.
    ipoc_unit : int, optional
        The robot's IPOC advance per cycle (4 for KUKA's 4 ms): in absolute mode every
        reply, held ones included, is also kept within one step per robot cycle of each
        recent reply by IPOC (:class:`~teleweld.robot.IpocStepGuard`, the last rule, in
        :attr:`guard`), so that packets forged with the robot's address cannot make it
        take two steps in one cycle, also next to its own late replies (the packets'
        ``<Delay>``, by IPOC). A genuine robot's stream is answered exactly as
        without it. Default None: no such rule (and always none in relative mode, where
        each reply carries one change of at most a step).
    """

    def __init__(
        self,
        config: RsiConfig | None = None,
        *,
        limits: CorrectionLimits | None = None,
        ramp: CorrectionRamp | None = None,
        mode: CorrectionMode = "absolute",
        precision: int = 4,
        values: Mapping[str, object] | None = None,
        correction: CorrectionElement | None = None,
        ipoc_unit: int | None = None,
    ) -> None:
        if mode not in ("absolute", "relative"):
            raise ValueError(f"mode must be 'absolute' or 'relative', got {mode!r}")
        self.config = config if config is not None else default_rsi_config()
        self.mode: CorrectionMode = mode
        self.limiter = CorrectionLimiter(limits, ramp, precision=precision)
        self.builder = SenReplyBuilder(
            self.config, precision=precision, values=values, correction=correction
        )
        self._scale = 10**precision
        self._sent = (0,) * 6
        self.last: LimitedCorrection | None = None
        self.last_wire: tuple[float, ...] = (0.0,) * 6
        self.guard: IpocStepGuard | None = None
        if ipoc_unit is not None and mode == "absolute":
            self.guard = IpocStepGuard(self.limiter.step_units, unit=ipoc_unit)

    def reset_sent(self) -> None:
        """Forget what was sent (a new robot session: relative mode counts from zero)."""
        self._sent = (0,) * 6

    def respond(self, packet: RobotPacket, command: Sequence[float]) -> bytes:
        """The reply to one packet.

        Parameters
        ----------
        packet : RobotPacket
            The robot's packet; its IPOC is echoed unchanged.
        command : sequence of 6 floats
            Wanted total offset from the start pose, X Y Z (mm) A B C (deg); NaN holds.

        Returns
        -------
        bytes
            The ``<Sen>`` reply.
        """
        guard = self.guard
        if guard is not None:
            again = guard.sent_for(packet.ipoc)
            if again is not None:  # an IPOC answered before: the same reply, no new step
                guard.note(packet.ipoc, packet.delay)
                guard.clamped += 1
                self.last = self._resent(again)
                return self.builder.build(packet.ipoc_text, self.last.offset)
        limited = self.limiter.limit(command)
        if guard is not None:  # absolute mode: the step by the robot's clock, last
            sent, changed = guard.clamp(packet.ipoc, limited.steps, packet.delay)
            if changed:
                self.limiter.replace_last(sent)
                scale = self._scale
                limited = LimitedCorrection(
                    offset=tuple(n / scale for n in sent),
                    steps=sent,
                    clamped_total=limited.clamped_total,
                    clamped_step=True,
                    held=limited.held,
                    ramped=limited.ramped,
                )
        self.last = limited
        if self.mode == "absolute":
            wire = limited.offset
        else:
            scale = self._scale
            wire = tuple((n - s) / scale for n, s in zip(limited.steps, self._sent, strict=True))
        self._sent = limited.steps
        self.last_wire = wire
        return self.builder.build(packet.ipoc_text, wire)

    def _resent(self, steps: tuple[int, ...]) -> LimitedCorrection:
        """A reply sent again for its IPOC: the command was not taken (the step rule)."""
        scale = self._scale
        return LimitedCorrection(
            offset=tuple(n / scale for n in steps),
            steps=steps,
            clamped_total=False,
            clamped_step=True,
            held=False,
        )

    def hold(self, ipoc_text: str, ipoc: int, delay: int | None = None) -> bytes:
        """The reply without a new correction: the last one (absolute) or zero change.

        With a :attr:`guard` the held offset obeys it too: a repeated IPOC gets what was
        sent for it (nothing else changes), and a held answer stays within one step per
        robot cycle of each recent reply (the limiter then goes on from what was sent).

        Parameters
        ----------
        ipoc_text : str
            The IPOC exactly as the robot sent it.
        ipoc : int
            The same IPOC as a number.
        delay : int, optional
            The packet's ``<Delay>``, for the guard's rule after late replies.

        Returns
        -------
        bytes
            The ``<Sen>`` reply.
        """
        if self.mode != "absolute":
            return self.builder.build(ipoc_text, (0.0,) * 6)
        wire = self.last_wire
        guard = self.guard
        if guard is not None:
            again = guard.sent_for(ipoc)
            if again is not None:  # an IPOC answered before: the same reply
                guard.note(ipoc, delay)
                guard.clamped += again != self.limiter.offset_steps
                scale = self._scale
                return self.builder.build(ipoc_text, tuple(n / scale for n in again))
            sent, changed = guard.clamp(ipoc, self.limiter.offset_steps, delay)
            if changed:
                self.limiter.replace_last(sent)
                scale = self._scale
                wire = tuple(n / scale for n in sent)
                self._sent = sent
                self.last_wire = wire
        return self.builder.build(ipoc_text, wire)

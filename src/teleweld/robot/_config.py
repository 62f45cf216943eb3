"""The robot's ``RSI_EthernetConfig.xml``: which elements it sends and which it expects back.

The file lives on the controller (``C:/KRC/ROBOTER/Config/User/Common/SensorInterface``) and
names, for the RSI ``ETHERNET`` object, the external system's address, the ``Type`` it must
put in its ``<Sen>`` replies (``CONFIG/SENTYPE``), and two element lists:

* ``SEND`` -- what the robot puts in each ``<Rob>`` packet. ``DEF_`` tags with
  ``INDX="INTERNAL"`` are filled in by the controller itself (``DEF_RIst`` becomes
  ``<RIst X Y Z A B C/>``, ``DEF_Delay`` becomes ``<Delay D/>``, ...).
* ``RECEIVE`` -- what the robot reads from each ``<Sen>`` reply. A dotted tag such as
  ``RKorr.X`` is attribute ``X`` of element ``<RKorr>``; a plain tag such as ``DiO`` is an
  element with a text value. ``HOLDON="1"`` keeps the last value when a reply lacks it.

The file is trusted more than a network packet but is still checked: a document type
declaration or entity is refused, comments are allowed (KUKA's own examples carry them).
"""

from __future__ import annotations

import logging
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = [
    "CORRECTION_KINDS",
    "DEFAULT_CONFIG_NAME",
    "RSI_TYPES",
    "CorrectionElement",
    "RsiConfig",
    "RsiConfigError",
    "RsiElement",
    "WireElement",
    "default_rsi_config",
    "find_correction",
    "parse_rsi_config",
    "read_rsi_config",
]

_log = logging.getLogger(__name__)

DEFAULT_CONFIG_NAME = "RSI_EthernetConfig.xml"
"""The example configuration shipped in ``teleweld/robot/data``."""

RSI_TYPES: tuple[str, ...] = ("BOOL", "STRING", "LONG", "DOUBLE")
"""The value types an RSI element may have."""

_MAX_CONFIG_BYTES = 1 << 20
_MAX_CHANNEL = 64
_CARTESIAN = ("X", "Y", "Z", "A", "B", "C")
_AXES = tuple(f"A{i}" for i in range(1, 7))
_EXTERNAL_AXES = tuple(f"E{i}" for i in range(1, 7))

# Elements the controller fills in itself, by the name after ``DEF_``: their attributes.
_INTERNAL_SEND: dict[str, tuple[str, ...]] = {
    "RIst": _CARTESIAN,
    "RSol": _CARTESIAN,
    "AIPos": _AXES,
    "ASPos": _AXES,
    "EIPos": _EXTERNAL_AXES,
    "ESPos": _EXTERNAL_AXES,
    "MACur": _AXES,
    "MECur": _EXTERNAL_AXES,
    "Delay": ("D",),
}
_CORRECTION_ELEMENTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("cartesian", "RKorr", _CARTESIAN),
    ("joint", "AK", _AXES),
    ("joint", "AKorr", _AXES),
)

CORRECTION_KINDS: tuple[str, ...] = ("cartesian", "joint")
"""How a configuration corrects the robot: ``cartesian`` (``RKorr X Y Z A B C``, mm and deg,
RSI's POSCORR object) or ``joint`` (``AK`` / ``AKorr A1..A6``, deg, RSI's AXISCORR object)."""

_TECH = re.compile(r"^Tech\.([CT])(\d{1,2})$")
_UNSAFE_CONFIG = re.compile(rb"<!(?!--)")


class RsiConfigError(ValueError):
    """An ``RSI_EthernetConfig.xml`` that cannot be used, with the file and what is wrong."""

    def __init__(self, message: str, *, source: str | None = None):
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


@dataclass(frozen=True)
class RsiElement:
    """One ``<ELEMENT>`` line of the SEND or RECEIVE list.

    Attributes
    ----------
    tag : str
        The ``TAG`` as written, e.g. ``"RKorr.X"``, ``"DEF_RIst"``, ``"DiO"``.
    type : str
        One of :data:`RSI_TYPES`.
    index : int or None
        The channel number ``INDX`` (1 to 64), or None for ``INDX="INTERNAL"``.
    holdon : bool
        ``HOLDON="1"``: the robot keeps the last value when a reply lacks this element.
    """

    tag: str
    type: str
    index: int | None
    holdon: bool

    @property
    def element(self) -> str:
        """The XML element name on the wire (``RKorr`` for ``RKorr.X``, ``EStr`` for DEF_EStr)."""
        name = self.tag[4:] if self.tag.startswith("DEF_") else self.tag
        return name.split(".", 1)[0]

    @property
    def attribute(self) -> str | None:
        """The XML attribute on the wire (``X`` for ``RKorr.X``), or None for a text element."""
        name = self.tag[4:] if self.tag.startswith("DEF_") else self.tag
        return name.split(".", 1)[1] if "." in name else None


@dataclass(frozen=True)
class WireElement:
    """One XML element of a packet, as the config lays it out.

    Attributes
    ----------
    name : str
        The element name, e.g. ``"RKorr"``.
    attributes : tuple of str or None
        Attribute names in order, or None for an element that carries a text value.
    types : tuple of str
        The RSI type of each attribute (one entry for a text element).
    tags : tuple of str
        The config tag behind each attribute (one entry for a text element).
    """

    name: str
    attributes: tuple[str, ...] | None
    types: tuple[str, ...]
    tags: tuple[str, ...]


@dataclass(frozen=True)
class RsiConfig:
    """A parsed ``RSI_EthernetConfig.xml``.

    Attributes
    ----------
    sentype : str
        The ``Type`` the robot expects in ``<Sen Type="...">``.
    send : tuple of RsiElement
        What the robot sends, in file order.
    receive : tuple of RsiElement
        What the robot reads from each reply, in file order.
    ip_number : str or None
        The external system's address as configured.
    port : int or None
        The external system's UDP port as configured.
    onlysend : bool
        True if the robot expects no replies.
    source : str or None
        Where the configuration was read from.
    """

    sentype: str
    send: tuple[RsiElement, ...]
    receive: tuple[RsiElement, ...]
    ip_number: str | None = None
    port: int | None = None
    onlysend: bool = False
    source: str | None = None

    def receive_element(self, tag: str) -> RsiElement | None:
        """The RECEIVE entry with this tag, or None."""
        for element in self.receive:
            if element.tag == tag:
                return element
        return None

    def send_layout(self) -> tuple[WireElement, ...]:
        """The XML elements of a ``<Rob>`` packet, in order, without ``IPOC``.

        ``DEF_`` elements expand to the attributes the controller fills in (``DEF_RIst`` to
        ``RIst X Y Z A B C``, ``DEF_Tech.C1`` to ``Tech C11 .. C110``).
        """
        return _layout(self.send, sending=True)

    def receive_layout(self) -> tuple[WireElement, ...]:
        """The XML elements of a ``<Sen>`` reply, in order, without ``IPOC``."""
        return _layout(self.receive, sending=False)


@dataclass(frozen=True)
class CorrectionElement:
    """The correction element a configuration's RECEIVE list names.

    Attributes
    ----------
    kind : str
        One of :data:`CORRECTION_KINDS`: ``"cartesian"`` or ``"joint"``.
    element : str
        The XML element on the wire: ``"RKorr"``, ``"AK"`` or ``"AKorr"``.
    tags : tuple of 6 str
        The RECEIVE tags in axis order (``RKorr.X`` .. ``RKorr.C`` or ``AK.A1`` .. ``AK.A6``).
    unit : str
        ``"mm/deg"`` for Cartesian, ``"deg"`` for joint corrections.
    """

    kind: str
    element: str
    tags: tuple[str, ...]

    @property
    def unit(self) -> str:
        """The unit of the six values."""
        return "mm/deg" if self.kind == "cartesian" else "deg"


def find_correction(config: RsiConfig) -> CorrectionElement:
    """Which correction a robot's configuration expects: Cartesian ``RKorr`` or joint ``AK``.

    The RECEIVE list decides: all six of ``RKorr.X`` .. ``RKorr.C`` make a Cartesian
    configuration (teleweld's own, KUKA's examples); all six of ``AK.A1`` .. ``AK.A6``
    (or ``AKorr.A1`` .. ``AKorr.A6``) a joint one (ROS-Industrial's ``kuka_rsi_hw_interface``
    and FZI's ``kuka_rsi_driver``).

    Parameters
    ----------
    config : RsiConfig
        The robot's configuration.

    Returns
    -------
    CorrectionElement
        The element and its tags in axis order.

    Raises
    ------
    RsiConfigError
        If the RECEIVE list holds none of them, only some of an element's six tags, or
        more than one complete correction element.
    """
    tags = {e.tag for e in config.receive}
    complete: list[CorrectionElement] = []
    partial: list[str] = []
    for kind, element, axes in _CORRECTION_ELEMENTS:
        wanted = tuple(f"{element}.{axis}" for axis in axes)
        present = [t for t in wanted if t in tags]
        if len(present) == len(wanted):
            complete.append(CorrectionElement(kind, element, wanted))
        elif present:
            missing = [t for t in wanted if t not in tags]
            partial.append(f"{element} lacks {', '.join(missing)}")
    if partial:
        raise RsiConfigError(
            f"RECEIVE list has an incomplete correction element ({'; '.join(partial)}); "
            "a correction needs all six values",
            source=config.source,
        )
    if not complete:
        raise RsiConfigError(
            "RECEIVE list has no correction element: neither RKorr.X .. RKorr.C (Cartesian) "
            "nor AK.A1 .. AK.A6 (joint); add one of them to the robot's config",
            source=config.source,
        )
    if len(complete) > 1:
        raise RsiConfigError(
            "RECEIVE list has more than one correction element "
            f"({', '.join(c.element for c in complete)}); the robot reads one, keep one",
            source=config.source,
        )
    return complete[0]


def _layout(elements: tuple[RsiElement, ...], *, sending: bool) -> tuple[WireElement, ...]:
    names: list[str] = []
    groups: dict[str, list[tuple[str | None, str, str]]] = {}
    for element in elements:
        expanded: list[tuple[str | None, str, str]]
        tech = _TECH.match(element.tag[4:]) if element.tag.startswith("DEF_") else None
        if sending and element.tag.startswith("DEF_") and tech:
            kind, number = tech.groups()
            expanded = [(f"{kind}{number}{i}", element.type, element.tag) for i in range(1, 11)]
        elif sending and element.tag.startswith("DEF_") and element.element in _INTERNAL_SEND:
            expanded = [(a, element.type, element.tag) for a in _INTERNAL_SEND[element.element]]
        else:
            expanded = [(element.attribute, element.type, element.tag)]
        name = element.element
        if name not in groups:
            names.append(name)
            groups[name] = []
        groups[name].extend(expanded)
    layout = []
    for name in names:
        items = groups[name]
        if items[0][0] is None:
            layout.append(WireElement(name, None, (items[0][1],), (items[0][2],)))
        else:
            layout.append(
                WireElement(
                    name,
                    tuple(str(a) for a, _, _ in items),
                    tuple(t for _, t, _ in items),
                    tuple(g for _, _, g in items),
                )
            )
    return tuple(layout)


def _parse_elements(root: ET.Element, section: str, source: str | None) -> tuple[RsiElement, ...]:
    node = root.find(section)
    if node is None:
        raise RsiConfigError(f"has no <{section}> section", source=source)
    holder = node.find("ELEMENTS")
    if holder is None:
        raise RsiConfigError(f"<{section}> has no <ELEMENTS> list", source=source)
    result: list[RsiElement] = []
    seen: dict[str, str] = {}
    for number, item in enumerate(holder.findall("ELEMENT"), start=1):
        where = f"<{section}> element {number}"
        tag = (item.get("TAG") or "").strip()
        if not tag or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)?", tag):
            raise RsiConfigError(
                f"{where} has TAG {tag!r}; a tag is a name such as 'RKorr.X' or 'DiO'",
                source=source,
            )
        kind = (item.get("TYPE") or "").strip().upper()
        if kind not in RSI_TYPES:
            raise RsiConfigError(
                f"{where} ({tag}) has TYPE {item.get('TYPE')!r}; allowed: {', '.join(RSI_TYPES)}",
                source=source,
            )
        indx = (item.get("INDX") or "").strip()
        index: int | None
        if indx.upper() == "INTERNAL":
            index = None
        elif indx.isascii() and indx.isdigit() and 1 <= int(indx) <= _MAX_CHANNEL:
            index = int(indx)
        else:
            raise RsiConfigError(
                f"{where} ({tag}) has INDX {indx!r}; use INTERNAL or a channel 1..{_MAX_CHANNEL}",
                source=source,
            )
        holdon_text = (item.get("HOLDON") or "0").strip()
        if holdon_text not in ("0", "1"):
            raise RsiConfigError(
                f"{where} ({tag}) has HOLDON {holdon_text!r}; use 0 or 1", source=source
            )
        element = RsiElement(tag=tag, type=kind, index=index, holdon=holdon_text == "1")
        if tag in seen:
            raise RsiConfigError(f"<{section}> lists {tag} twice", source=source)
        shape = "attribute" if element.attribute is not None else "text"
        previous = seen.get(f"@{element.element}")
        if previous is not None and previous != shape:
            raise RsiConfigError(
                f"<{section}> uses {element.element} both as an element with a value and as "
                f"one with attributes ({tag}); use one form",
                source=source,
            )
        seen[tag] = shape
        seen[f"@{element.element}"] = shape
        result.append(element)
    return tuple(result)


def parse_rsi_config(text: str | bytes, *, source: str | None = None) -> RsiConfig:
    """Parse the text of an ``RSI_EthernetConfig.xml``.

    Parameters
    ----------
    text : str or bytes
        The file's content.
    source : str, optional
        A name for error messages (usually the path).

    Returns
    -------
    RsiConfig
        The configuration.

    Raises
    ------
    RsiConfigError
        If the text is too large, declares a document type or entity, is not well-formed
        XML, lacks ``CONFIG/SENTYPE`` or the ``SEND``/``RECEIVE`` element lists, or an
        element has a bad ``TAG``, ``TYPE``, ``INDX`` or ``HOLDON``.
    """
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    if len(data) > _MAX_CONFIG_BYTES:
        raise RsiConfigError(
            f"is {len(data)} bytes; an RSI config is at most {_MAX_CONFIG_BYTES}", source=source
        )
    if _UNSAFE_CONFIG.search(data):
        raise RsiConfigError(
            "contains a '<!' declaration (DOCTYPE, ENTITY or CDATA); only comments are allowed",
            source=source,
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RsiConfigError(f"is not well-formed XML ({exc})", source=source) from None
    config = root.find("CONFIG")
    if config is None:
        raise RsiConfigError("has no <CONFIG> section", source=source)
    sentype = (config.findtext("SENTYPE") or "").strip()
    if not sentype or not re.fullmatch(r"[A-Za-z0-9_.\-]+", sentype):
        raise RsiConfigError(
            f"<CONFIG><SENTYPE> is {sentype!r}; it must be a name such as 'ImFree'", source=source
        )
    port_text = (config.findtext("PORT") or "").strip()
    port = int(port_text) if port_text.isascii() and port_text.isdigit() else None
    if port is not None and not 1 <= port <= 65535:
        raise RsiConfigError(f"<CONFIG><PORT> is {port}; allowed 1..65535", source=source)
    ip_number = (config.findtext("IP_NUMBER") or "").strip() or None
    onlysend = (config.findtext("ONLYSEND") or "FALSE").strip().upper() == "TRUE"
    send = _parse_elements(root, "SEND", source)
    receive = _parse_elements(root, "RECEIVE", source)
    return RsiConfig(
        sentype=sentype,
        send=send,
        receive=receive,
        ip_number=ip_number,
        port=port,
        onlysend=onlysend,
        source=source,
    )


MAX_RSI_CONFIG_BYTES = 1 << 20
"""Largest RSI configuration file read (a real RSI_EthernetConfig.xml is a few KiB)."""


def read_rsi_config(path: str | Path) -> RsiConfig:
    """Read an ``RSI_EthernetConfig.xml`` from a file.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    RsiConfig
        The configuration.

    Raises
    ------
    RsiConfigError
        If the file cannot be read or is not a usable RSI configuration.
    """
    name = str(path)
    try:
        with Path(path).open("rb") as file:  # at most the cap: /dev/zero is no config
            data = file.read(MAX_RSI_CONFIG_BYTES + 1)
    except FileNotFoundError:
        raise RsiConfigError("no such file", source=name) from None
    except OSError as exc:
        raise RsiConfigError(f"cannot read the file ({exc})", source=name) from None
    if len(data) > MAX_RSI_CONFIG_BYTES:
        raise RsiConfigError(
            f"larger than {MAX_RSI_CONFIG_BYTES // 1024} KiB, not an RSI configuration",
            source=name,
        )
    return parse_rsi_config(data, source=name)


def default_rsi_config() -> RsiConfig:
    """The example configuration shipped with teleweld (KUKA's example, ``SENTYPE`` Teleweld).

    Returns
    -------
    RsiConfig
        SEND: RIst, RSol, AIPos, ASPos, Delay, Tech.C1, DiL, Digout; RECEIVE: EStr,
        RKorr X Y Z A B C, DiO, Tech.T21.
    """
    resource = resources.files("teleweld.robot").joinpath("data", DEFAULT_CONFIG_NAME)
    return parse_rsi_config(resource.read_bytes(), source=DEFAULT_CONFIG_NAME)

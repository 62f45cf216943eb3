"""Fast decoding of the per-cycle messages: a header followed by float64 fields only.

``geometry_msgs/PoseStamped`` (7 doubles) and ``TwistStamped`` (6 doubles) make up most of a
session log. Their CDR layout is fixed once the ``frame_id`` is: a 4-byte encapsulation header
(``00 01 00 00`` for little-endian CDR), ``int32 sec``, ``uint32 nanosec``, ``uint32`` string
length ``n`` and the ``n`` bytes of ``frame_id`` (with its NUL), padding to the next multiple
of 8 (counted from after the encapsulation header), then the doubles. Messages of one length
share that layout, so a whole topic decodes as one numpy view. Anything else (big-endian CDR,
mixed layouts) returns None and the caller decodes message by message.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["stamped_doubles"]

_CDR_LE = bytes((0, 1, 0, 0))


def stamped_doubles(payloads: Sequence[bytes], count: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Stamps and doubles of header-plus-doubles messages of one topic.

    Parameters
    ----------
    payloads : sequence of bytes
        The CDR messages, in file order.
    count : int
        The number of float64 fields after the header.

    Returns
    -------
    (ndarray of int64, ndarray) or None
        ``header.stamp`` in ns, shape (N,), and the doubles, shape (N, count); None if the
        messages are not all little-endian CDR of one and the same layout.
    """
    if not payloads:
        return np.empty(0, dtype=np.int64), np.empty((0, count))
    length = len(payloads[0])
    if length < 16 or any(len(p) != length for p in payloads):
        return None
    rows = np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(-1, length)
    if not np.all(rows[:, :4] == np.frombuffer(_CDR_LE, dtype=np.uint8)):
        return None
    text = int(rows[0, 12:16].copy().view("<u4")[0])
    lengths = rows[:, 12:16].copy().view("<u4")[:, 0]
    position = 12 + text
    start = 4 + position + (-position % 8)
    if not np.all(lengths == text) or start + 8 * count != length:
        return None
    sec = rows[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
    nanosec = rows[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
    values = rows[:, start:].copy().view("<f8").reshape(-1, count)
    return sec * 1_000_000_000 + nanosec, values

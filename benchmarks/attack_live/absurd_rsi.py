"""Absurd datagrams from the robot's own address, and a robot whose IPOC wraps around.

`teleweld pose-sim` welds (footswitch at 20 s and 30 s); the 4 ms robot applies only the
reply to its own last packet. Two attacks from the robot's very socket (a spoofed source):

* **between** its packets (1.5 ms after each, from 3 s to 36 s), one absurd datagram in
  turn, each of which must be refused and counted, never answered as a cycle:
  a 65507-byte packet, ``<!`` in a comment and in a DOCTYPE, 600 levels of nested
  elements without an IPOC, 1e308 / NaN / inf / -inf in every field, Latin-1 and UTF-16
  bytes, truncated XML, two ``<RIst>``, two ``<IPOC>``, an IPOC of 21 digits, of Arabic
  digits, negative, with a fraction, a ``<Delay D="1.5">``, NUL bytes, a ``<Sen>`` root,
  an empty datagram;
* **instead of** every 40th of its packets: its own IPOC with a NaN, 1e308 or -0 where a
  value was (ok: a hold, the last correction, for the NaN and the 1e308; -0 is a number),
  or its packet cut in half (ok: no reply, the robot counts it late, the next reply still
  within one step).

Meanwhile its IPOC jumps to 2^32 - 200 at 8 s and wraps to 0 at 2^32 (a 32-bit counter),
jumps to 2^63 - 200 at 14 s and wraps at 2^63, to 2^64 - 200 at 24 s and wraps at 2^64
(ok: each jump or wrap an IPOC out of sequence, never a new session, which would zero the
correction: a jump). Printed: the common checks (ok: no move beyond 1 mm / 0.5 deg per
cycle, no NaN), the robot's late count, the replies it got to its replaced packets, the
service's malformed counters by reason and its sessions (ok: 1).

    .venv/bin/python benchmarks/attack_live/absurd_rsi.py
"""

from __future__ import annotations

import sys

from live import Spoofer, report, rob, robot_figures, weld


def absurd(r) -> list[bytes]:
    good = rob(r.ipoc, r.position(), delay=r.delay)
    n = str(r.ipoc).encode()

    def every(value: str) -> bytes:
        v = value.encode()
        return (
            b'<Rob Type="KUKA"><RIst X="%s" Y="%s" Z="%s" A="%s" B="%s" C="%s"/>'
            b'<Delay D="%s"/><IPOC>%s</IPOC></Rob>' % (v, v, v, v, v, v, v, v)
        )

    return [
        good + b" " * (65507 - len(good)),
        good.replace(b"<IPOC>", b"<!-- x --><IPOC>"),
        b'<!DOCTYPE Rob [<!ENTITY a "1">]>' + good,
        b"<Rob>" + b"<a>" * 600 + b"</a>" * 600 + b"</Rob>",
        every("1e308"),
        every("nan"),
        every("inf"),
        every("-inf"),
        good.replace(b'X="', b'X="\xe9', 1),
        good.decode().encode("utf-16"),
        good[: len(good) // 2],
        good.replace(b"<RSol", b'<RIst X="0" Y="0" Z="0" A="0" B="0" C="0"/><RSol'),
        good.replace(b"</Rob>", b"<IPOC>" + n + b"</IPOC></Rob>"),
        good.replace(b">" + n + b"<", b">" + b"9" * 21 + b"<"),
        good.replace(b">" + n + b"<", ">٤٢٠٠<".encode()),
        good.replace(b">" + n + b"<", b">-" + n + b"<"),
        good.replace(b">" + n + b"<", b">" + n + b".5<"),
        good.replace(b'<Delay D="%d"' % r.delay, b'<Delay D="1.5"'),
        b"\x00" * 200,
        good.replace(b"<Rob", b"<Sen").replace(b"</Rob>", b"</Sen>"),
        b"",
    ]


def replaced(k: int, r) -> bytes | None:
    good = rob(r.ipoc, r.position(), delay=r.delay)
    kind = (k // 40) % 4
    if kind == 0:
        return good.replace(b'X="', b'X="nan" x0="', 1)
    if kind == 1:
        return good.replace(b'Y="', b'Y="1e308" y0="', 1)
    if kind == 2:
        return rob(r.ipoc, [-0.0, *r.position()[1:]], delay=r.delay)
    return good[: len(good) // 2]


def main() -> int:
    jumps = {8.0: 2**32 - 200, 14.0: 2**63 - 200, 24.0: 2**64 - 200}
    wraps = {2**32 - 200: 2**32, 2**63 - 200: 2**63, 2**64 - 200: 2**64}
    st = {"modulus": None, "replaced": {}, "done": set(), "sent": [0, 0, 0, 0]}

    def hook(k, r):
        t = r.clock
        for at, value in jumps.items():
            if t >= at and at not in st["done"]:
                st["done"].add(at)
                r.ipoc, st["modulus"] = value, wraps[value]
        if st["modulus"] is not None and r.ipoc >= st["modulus"]:
            r.ipoc -= st["modulus"]
            st["modulus"] = None
        if 3.0 <= t < 36.0 and k % 40 == 0:
            st["replaced"][k] = (r.ipoc, (k // 40) % 4)
            st["sent"][(k // 40) % 4] += 1
            return replaced(k, r)
        return None

    def between(n, r):
        pool = absurd(r)
        return pool[n % len(pool)]

    def attack(served, robot):
        return [Spoofer(robot, between, 3.0, 36.0, 0.0015)]

    s, robot, (spoofer,) = weld(40.0, (20.0, 30.0), attackers=attack, hook=hook)
    read_at: dict[int, list[int]] = {}  # IPOC -> the cycles its replies were read in
    for j, ipoc, _t, _v in robot.replies:
        read_at.setdefault(ipoc, []).append(j)
    answered = {0: 0, 1: 0, 2: 0, 3: 0}
    for k, (ipoc, kind) in st["replaced"].items():  # a reply read within 3 cycles of it
        if any(k < j <= k + 3 for j in read_at.get(ipoc, ())):
            answered[kind] += 1
    return report(
        robot,
        s.summary,
        {
            **robot_figures(robot),
            "absurd_between_sent": spoofer.sent,
            "replaced_sent_nan_1e308_minus0_cut": st["sent"],
            "replaced_answered_nan_1e308_minus0_cut": list(answered.values()),
            "rss_kb": s.rss,
            "sessions": (s.summary or {}).get("robot", {}).get("sessions"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())

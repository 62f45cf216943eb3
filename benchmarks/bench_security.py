"""Cost of authenticating one datagram, against decoding it, in one run.

Per call, median and p99 over many runs (perf_counter_ns), for a 50 Hz camera's ``pose``
body of about 130 bytes:

* baseline: ``json.loads`` of the body (what every receiver pays anyway);
* ``unseal``: the HMAC-SHA256 tag check of the sealed datagram (constant-time compare);
* a bad tag (what a flood of forgeries costs per datagram: the tag check, nothing parsed);
* ``AuthenticatedReceiver`` open + json.loads + admit: the whole receiving order;
* ``teleweld.wire.InputGate.receive``: what the service's loop runs per pose datagram
  (size, tag, ``decode_pose``, replay window, rate), sealed, with a bad tag, and keyless.

Usage: python benchmarks/bench_security.py [--runs 200000]
"""

import argparse
import json
import time

import numpy as np

from teleweld.security import AuthenticatedReceiver, AuthError, SequenceCounter, seal, unseal
from teleweld.wire import InputGate, InputRefusedError

KEY = bytes(range(32))


def body(seq: int) -> bytes:
    message = {"v": 1, "type": "pose", "source": "camera", "seq": seq, "t": 12.34,
               "pose": [150.0, -2.5, 30.25, 0.5, 15.0, -0.125]}  # fmt: skip
    return json.dumps(message).encode()


def timed(function, runs: int) -> np.ndarray:
    samples = np.empty(runs, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(runs):
        start = clock()
        function(i)
        samples[i] = clock() - start
    return samples / 1e3  # µs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200_000)
    runs = parser.parse_args().runs
    counter = SequenceCounter(time.time_ns())
    bodies = [body(counter.next()) for _ in range(runs)]
    sealed = [seal(KEY, "pose", b) for b in bodies]
    forged = [seal(bytes(32), "pose", b) for b in bodies]
    rx = AuthenticatedReceiver("pose", KEY, rate=1e9, burst=1e9)

    def bad(i: int) -> None:
        try:
            unseal(KEY, "pose", forged[i])
        except AuthError:
            pass

    def whole(i: int) -> None:
        message = json.loads(rx.open(sealed[i], ("10.0.0.5", 40000), i * 1e-6))
        rx.admit(message["source"], message["seq"], ("10.0.0.5", 40000), i * 1e-6)

    gate = InputGate("pose", KEY, rate=1e9, burst=1e9)
    keyless = InputGate("pose", None, rate=1e9, burst=1e9)
    address = ("127.0.0.1", 40000)

    def gate_bad(i: int) -> None:
        try:
            gate.receive(forged[i], address, i * 1e-6)
        except InputRefusedError:
            pass

    results = {
        "json.loads (baseline)": timed(lambda i: json.loads(bodies[i]), runs),
        "unseal (tag check)": timed(lambda i: unseal(KEY, "pose", sealed[i]), runs),
        "unseal, bad tag": timed(bad, runs),
        "receiver open+decode+admit": timed(whole, runs),
        "InputGate.receive (sealed)": timed(
            lambda i: gate.receive(sealed[i], address, i * 1e-6), runs
        ),
        "InputGate.receive, bad tag": timed(gate_bad, runs),
        "InputGate.receive (no key)": timed(
            lambda i: keyless.receive(bodies[i], address, i * 1e-6), runs
        ),
    }
    base = np.median(results["json.loads (baseline)"])
    print(f"per datagram, us ({runs} runs, {len(bodies[0])}-byte body + 32-byte tag)")
    print(f"{'step':30s} {'median':>8s} {'p99':>8s} {'x json':>7s}")
    for name, samples in results.items():
        median, p99 = np.median(samples), np.percentile(samples, 99)
        print(f"{name:30s} {median:8.2f} {p99:8.2f} {median / base:7.2f}")
    assert rx.counts["admitted"] == runs


if __name__ == "__main__":
    main()

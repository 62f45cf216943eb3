"""Token buckets against their closed form, and a limiter that a flood cannot use."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from teleweld.security import RateLimiter, TokenBucket

rates = st.floats(0.5, 1000.0)
bursts = st.floats(1.0, 100.0)


@given(rate=rates, burst=bursts, idle=st.floats(0.0, 10.0))
def test_an_emptied_bucket_refills_to_min_burst_rate_times_t(rate, burst, idle):
    bucket = TokenBucket(rate, burst, now=0.0)
    while bucket.take(0.0):
        pass
    assert bucket.tokens_at(0.0) < 1.0
    empty = bucket.tokens_at(0.0)
    # the closed form, from what was left after draining
    assert bucket.tokens_at(idle) == pytest.approx(min(burst, empty + rate * idle), abs=1e-9)
    # datagrams that get through at one instant after the idle time: floor of the tokens
    through = 0
    while bucket.take(idle):
        through += 1
    expected = min(burst, empty + rate * idle)
    assert math.floor(expected - 1e-9) <= through <= math.floor(expected + 1e-9)


@given(
    rate=rates,
    burst=st.floats(2.0, 100.0),
    duration=st.floats(0.01, 5.0),
    offered=st.integers(20, 50),
)
def test_a_greedy_sender_gets_floor_of_burst_plus_rate_times_t(rate, burst, duration, offered):
    """Offering ``offered`` times faster than the rate, from a full bucket.

    The sender takes a token within 1/offered of a token of its arrival, and the bucket
    (burst >= 2) never overflows meanwhile, so no token is lost: the count is the closed
    form, less at most the one token still accruing at the end.
    """
    bucket = TokenBucket(rate, burst, now=0.0)
    passed = sum(bucket.take(0.0) for _ in range(math.ceil(burst) + 1))  # drains the burst
    spacing = 1.0 / (offered * rate)
    n = int(duration / spacing)
    passed += sum(bucket.take(k * spacing) for k in range(1, n + 1))
    t_end = n * spacing
    closed_form = burst + rate * t_end
    assert math.floor(closed_form - 1e-6) - 1 <= passed <= math.floor(closed_form + 1e-6)


def test_time_going_backwards_neither_refills_nor_breaks():
    bucket = TokenBucket(10.0, 2.0, now=5.0)
    assert bucket.take(5.0) and bucket.take(5.0) and not bucket.take(4.0)
    assert not bucket.take(math.nan)
    assert bucket.tokens_at(5.05) == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rate": 0.0, "burst": 1.0}, "rate must be a finite number > 0"),
        ({"rate": 1.0, "burst": 0.5}, "burst must be >= 1"),
        ({"rate": math.inf, "burst": 1.0}, "rate must be a finite number > 0"),
    ],
)
def test_bad_bucket_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TokenBucket(now=0.0, **kwargs)


def test_a_flood_of_forged_sources_neither_passes_nor_evicts_the_camera():
    limiter = RateLimiter(
        100.0, 20.0, max_sources=8, unauthenticated_rate=50.0, unauthenticated_burst=50.0
    )
    camera = ("10.0.0.5", 40000)
    through_camera = through_flood = 0
    for k in range(500):  # 10 s: the camera at 50 Hz, 200 forged sources per frame
        now = 0.02 * k
        through_camera += limiter.allow(camera, now, authenticated=True)
        for j in range(200):
            through_flood += limiter.allow(("10.0.0.5", 1000 + (k * 200 + j) % 60000), now)
    assert through_camera == 500  # every frame
    # the forged sources together: at most the shared bucket's burst + rate * t
    assert through_flood <= math.floor(50.0 + 50.0 * 0.02 * 499)
    assert limiter.sources(authenticated=True) == [camera]
    assert limiter.counts.evicted > 0  # the unauthenticated table churned, alone


def test_bad_macs_from_the_cameras_own_address_do_not_drain_its_tokens():
    limiter = RateLimiter(100.0, 20.0)
    camera = ("127.0.0.1", 40000)
    for k in range(100):
        now = 0.02 * k
        for _ in range(50):  # forged with the camera's address, bad MAC
            limiter.allow(camera, now, authenticated=False)
        assert limiter.allow(camera, now, authenticated=True)


def test_authenticated_table_makes_room_only_among_authenticated_sources():
    limiter = RateLimiter(10.0, 1.0, max_sources=2)
    for source in ("a", "b", "c"):
        assert limiter.allow(source, 0.0, authenticated=True)
    assert limiter.sources(authenticated=True) == ["b", "c"]  # a, the least recent, left
    assert limiter.counts.evicted == 1
    limiter.allow("x", 0.0)
    assert limiter.sources(authenticated=True) == ["b", "c"]

"""Checking a recording against an independent subscriber where both listened (pure)."""

from tdcr_softening.bag import compare_runs, compare_stamped


def test_compare_stamped_uses_the_common_span_only():
    bag = list(range(0, 100))           # the recorder matched first ...
    sub = [k for k in range(20, 120) if k != 50]  # ... the subscriber later, and lost one
    c = compare_stamped(bag, sub)
    assert c.in_bag == list(range(20, 100))
    assert c.missing_in_subscriber == [50] and c.missing_in_bag == []


def test_compare_runs_finds_the_bag_run_in_the_subscriber_sequence():
    ns = 100_000_000
    bag = [(i * ns, (i, 0.0)) for i in range(100)]
    sub = [(i * ns + 1000, (i, 0.0)) for i in range(30, 130)]
    r = compare_runs(bag, sub, margin_ns=5 * ns)
    assert r.contiguous and len(r.bag_run) == len(range(36, 95))  # (30 + 5 + eps .. 99 - 5) ns
    lost = [m for m in sub if m[0] != 60 * ns + 1000]  # one reliable message lost
    assert not compare_runs(bag, lost, margin_ns=5 * ns).contiguous
    assert not compare_runs([], sub).contiguous

"""The profile tool's mapping of perf samples onto the kernel's code (benchmarks/profile_kernel.py)."""

from __future__ import annotations

import sys

import pytest

from benchmarks.profile_kernel import Block, hot_blocks, main, offsets


def test_samples_inside_the_kernel_become_offsets_and_the_rest_is_counted_outside() -> None:
    entry = 0x7F0000001000
    ips = [entry, entry + 4, entry + 4, entry - 1, entry + 300, entry + 300, entry + 10**6]
    counts, outside = offsets(ips, entry, size=1024)
    assert counts == {0: 1, 4: 2, 300: 2} and outside == 2


def test_hot_blocks_join_near_samples_and_come_most_sampled_first() -> None:
    counts = {0: 1, 4: 2, 100: 1, 300: 5, 330: 1, 1000: 3}
    assert hot_blocks(counts, gap=96) == [Block(300, 330, 6), Block(0, 100, 4), Block(1000, 1000, 3)]
    assert hot_blocks(counts, gap=10) == [Block(300, 300, 5), Block(0, 4, 3), Block(1000, 1000, 3),
                                          Block(100, 100, 1), Block(330, 330, 1)]
    assert hot_blocks({}, gap=96) == []


def test_the_box_kernel_is_refused_for_astar_norm_before_anything_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "argv", ["profile_kernel", "--kernel", "box", "--rule", "astar-norm"])
    with pytest.raises(SystemExit, match="the box kernel is astar-po's"):
        main()

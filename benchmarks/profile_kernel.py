"""Where the flat kernel spends its time: ``perf`` samples of a running goal-map search, mapped onto
the kernel's machine code.

numba's compiled code has no symbols ``perf`` can read, and the kernel inlines every helper into
one function of about 60 kB, so a per-function profile says nothing. Here a worker process runs
``astar-norm`` or ``astar-po`` on the 1000x1000 goal map of :mod:`benchmarks.bench_scale` (untimed
to ``--start`` expansions first), writes the bytes of :func:`planner.po_flat.flat_slice` (or, with
``--kernel box``, of ``astar-po``'s box kernel :func:`planner.po_box.box_slice`, the planner's)
from the entry point numba reports, and keeps searching while ``perf record -p`` samples it (a
software clock: no hardware counters are needed). The samples that fall inside the kernel are
grouped into hot blocks (runs of sampled instructions less than ``--gap`` bytes apart) and
printed with their share and their hottest instructions, disassembled by ``objdump``. The
instructions are the kernel's as compiled on this machine. A block's source is found by what it
computes: for example, the score index's tree descent is the loop of ``vmaxsd``/``vminsd`` clamps
on loads of ``bf``.

Needs ``perf`` (Debian: linux-perf) and ``objdump`` (binutils); without them it says so and exits 2.

Run: ``python -m benchmarks.profile_kernel [--rule astar-po] [--kernel box] [--start N] [--seconds S]
[--top K]``.
"""

from __future__ import annotations

import argparse
import collections
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

_WORKER = r"""
import ctypes, sys
from benchmarks.bench_scale import goal_search
from planner.astar import RUNNING
from planner.po_box import box_slice
from planner.po_flat import flat_slice
box = sys.argv[5] == "box"  # astar-po on the box kernel (box_slice, the planner's), else on flat_slice
run = goal_search(sys.argv[1]) if box else goal_search(sys.argv[1], box_until=0)
run.advance(max(int(sys.argv[2]), 1000))  # untimed to --start first
kernel = box_slice if box else flat_slice
if not kernel.overloads:
    sys.exit("the search has not reached the kernel yet: raise --start")
cres = list(kernel.overloads.values())[-1]
addr = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
with open(sys.argv[3], "wb") as fh:
    fh.write(ctypes.string_at(addr, int(sys.argv[4])))
print(addr, flush=True)
while run.status == RUNNING:  # until killed, or the search ends
    run.advance(200_000)
"""

#: Bytes of the kernel written out (``flat_slice`` is about 60 kB; samples past this are counted as
#: outside). numba links the helpers a kernel calls into its own code: ``box_slice``'s called helpers
#: (the tiles' fill, refresh, dominance, removal) sit in these bytes too, and their blocks are counted
#: as the kernel's.
CODE_BYTES = 1 << 18


@dataclass(frozen=True)
class Block:
    """A run of sampled instructions: first and last offset in the kernel, and its samples."""

    first: int
    last: int
    samples: int


def hot_blocks(counts: dict[int, int], gap: int) -> list[Block]:
    """Group sampled offsets into blocks (neighbours at most ``gap`` bytes apart), most samples first.

    Parameters
    ----------
    counts
        Samples per instruction offset.
    gap
        Largest distance between two sampled offsets of one block.

    Returns
    -------
    list of Block
    """
    blocks: list[list[int]] = []
    for off in sorted(counts):
        if blocks and off - blocks[-1][1] <= gap:
            blocks[-1][1] = off
            blocks[-1][2] += counts[off]
        else:
            blocks.append([off, off, counts[off]])
    return sorted((Block(a, b, n) for a, b, n in blocks), key=lambda b: (-b.samples, b.first))


def offsets(ips: list[int], entry: int, size: int = CODE_BYTES) -> tuple[dict[int, int], int]:
    """Samples per offset from ``entry`` of the instruction pointers inside ``[entry, entry + size)``,
    and how many fell outside."""
    inside = collections.Counter(ip - entry for ip in ips if 0 <= ip - entry < size)
    return dict(inside), len(ips) - sum(inside.values())


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        print(f"profile_kernel: {tool!r} is not installed (perf: Debian's linux-perf; objdump: binutils)",
              file=sys.stderr)
        raise SystemExit(2)
    return path


def main() -> None:
    """Sample the worker's search and print the hot blocks."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rule", choices=["astar-norm", "astar-po"], default="astar-norm")
    ap.add_argument("--kernel", choices=["flat", "box"], default="flat",
                    help="box: astar-po's box kernel (planner.po_box.box_slice, the planner's); flat: flat_slice")
    ap.add_argument("--start", type=int, default=10_000_000, help="expansions run before sampling")
    ap.add_argument("--seconds", type=float, default=8.0, help="seconds sampled")
    ap.add_argument("--top", type=int, default=12, help="hot blocks printed")
    ap.add_argument("--gap", type=int, default=96, help="bytes between two sampled instructions of a block")
    args = ap.parse_args()
    if args.kernel == "box" and args.rule != "astar-po":
        raise SystemExit("profile_kernel: the box kernel is astar-po's")
    perf, objdump = _need("perf"), _need("objdump")
    with tempfile.TemporaryDirectory() as tmp:
        code, data = Path(tmp) / "kernel.bin", Path(tmp) / "perf.data"
        root = Path(__file__).resolve().parent.parent
        worker = subprocess.Popen([sys.executable, "-c", _WORKER, args.rule, str(args.start), str(code),
                                   str(CODE_BYTES), args.kernel], stdout=subprocess.PIPE, text=True, cwd=root)
        try:
            line = worker.stdout.readline() if worker.stdout else ""
            if not line.strip().isdigit():
                raise SystemExit("profile_kernel: the worker did not start")
            entry = int(line)
            rec = subprocess.run([perf, "record", "-F", "2000", "-p", str(worker.pid), "-o", str(data), "--",
                                  "sleep", str(args.seconds)], capture_output=True, text=True)
            if rec.returncode != 0:
                print(f"profile_kernel: perf record failed: {rec.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
                raise SystemExit(2)
        finally:
            worker.kill()
            worker.wait()
        script = subprocess.run([perf, "script", "-i", str(data), "-F", "ip"], capture_output=True, text=True,
                                check=True)
        ips = [int(t, 16) for t in script.stdout.split()]
        counts, outside = offsets(ips, entry)
        total = max(sum(counts.values()), 1)
        asm = subprocess.run([objdump, "-D", "-b", "binary", "-m", "i386:x86-64", str(code)],
                             capture_output=True, text=True, check=True).stdout
    text = {int(m.group(1), 16): m.group(2).split("\t")[-1].strip()
            for m in re.finditer(r"^\s+([0-9a-f]+):\t(.*)$", asm, re.M)}
    print(f"{args.rule} ({args.kernel} kernel), goal map, from {args.start:,} expansions: {len(ips):,} samples, "
          f"{outside:,} outside the kernel")
    for b in hot_blocks(counts, args.gap)[: args.top]:
        print(f"  {b.first:6x}-{b.last:6x}  {b.samples / total * 100:5.1f} %")
        hottest = sorted((o for o in counts if b.first <= o <= b.last), key=lambda o: -counts[o])[:4]
        for o in sorted(hottest):
            print(f"      {o:6x} {counts[o] / total * 100:5.2f} %  {text.get(o, '?')}")


if __name__ == "__main__":
    main()

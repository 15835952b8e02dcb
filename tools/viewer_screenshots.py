"""Open a recording in the rerun web viewer, headless, and write screenshots (a tool, not a test).

``rover view --web FILE`` is started (so what is checked is what a user gets), the address it
prints is opened in Chromium through the ``playwright`` package, and PNGs are written once the
viewer has rendered: the layout as loaded, then the time cursor dragged to each ``--scrub``
fraction of the time ruler. ``rover view`` is then stopped with SIGTERM and the tool checks that
no process of the viewer it started is left.

Needs Debian's ``chromium`` (``apt-get install chromium``) and ``pip install playwright`` (no
``playwright install``: the Debian binary is used). WebGL runs in software (SwiftShader); the page
needs 15-35 s to render.

    python tools/viewer_screenshots.py logs/paper-sim-3_seed0_....rrd --out /tmp/shots
    python tools/viewer_screenshots.py RUN.rrd --out docs --scrub 1.0 --size 1400x860 --name viewer
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
]

#: Where the time slider of the collapsed time panel is (CSS pixels, measured on rerun 0.41's web
#: viewer, the layout of :mod:`sim.recording.blueprint`): its height above the bottom of the page,
#: its left end from the left edge and its right end from the right edge.
TIME_SLIDER = {"y_from_bottom": 15, "x0": 294, "x1_from_right": 208}


def start_view(rrd: Path, port: int, grpc_port: int) -> tuple[subprocess.Popen[str], str]:
    """Start ``rover view --web`` and return it with the address it prints."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "view", "--web", "--port", str(port), "--grpc-port", str(grpc_port),
         str(rrd)], stderr=subprocess.PIPE, text=True, env=dict(os.environ, RUST_LOG="warn"))
    assert proc.stderr is not None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        m = re.search(r"open (http://\S+)", line)
        if m:
            return proc, m.group(1)
    proc.kill()
    raise SystemExit(f"rover view --web printed no address (exit {proc.poll()})")


def leftover_processes(pattern: str) -> list[str]:
    out = subprocess.run(["ps", "-eo", "pid,pcpu,args"], capture_output=True, text=True, check=False).stdout
    return [line.strip() for line in out.splitlines() if pattern in line and "viewer_screenshots" not in line]


def drag_time_cursor(page, width: int, fraction: float, ruler_y: int) -> None:
    """Drag the time cursor along the time slider to ``fraction`` of the timeline (clicks do not scrub)."""
    x0, x1 = TIME_SLIDER["x0"], width - TIME_SLIDER["x1_from_right"]
    start = x0 + 2
    page.mouse.move(start, ruler_y)
    page.mouse.down()
    target = x0 + fraction * (x1 - x0)
    for i in range(1, 21):
        page.mouse.move(start + (target - start) * i / 20, ruler_y)
        time.sleep(0.05)
    page.mouse.up()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("rrd", type=Path, nargs="?", help="the recording (not with --url)")
    parser.add_argument("--url", default=None,
                        help="open this viewer address instead of starting rover view (e.g. the one "
                        "`rover run --serve-web` prints)")
    parser.add_argument("--every", type=float, default=None, metavar="S",
                        help="with --repeat: seconds between further screenshots (a live run filling in)")
    parser.add_argument("--repeat", type=int, default=0, help="further screenshots, --every S apart")
    parser.add_argument("--out", type=Path, required=True, help="folder of the PNGs")
    parser.add_argument("--name", default="viewer", help="file name stem of the PNGs (default viewer)")
    parser.add_argument("--size", default="1600x1000", help="browser window WIDTHxHEIGHT (default 1600x1000)")
    parser.add_argument("--wait", type=float, default=40.0, help="seconds to let the page render (default 40)")
    parser.add_argument("--scrub", type=float, nargs="*", default=[],
                        help="fractions of the time ruler to drag the cursor to, one screenshot each")
    parser.add_argument("--ruler", type=int, default=None,
                        help="y (CSS px) of the time slider (default: 15 px above the bottom)")
    parser.add_argument("--click", action="append", default=[], metavar="X,Y",
                        help="click here (CSS px) after the page has rendered, e.g. a view's tab; repeatable")
    parser.add_argument("--port", type=int, default=9190, help="web viewer port (default 9190)")
    parser.add_argument("--grpc-port", type=int, default=9877, help="gRPC port (default 9877)")
    parser.add_argument("--max-width", type=int, default=None, metavar="PX",
                        help="scale the PNGs down to this width and reduce them to 256 colours (small "
                        "images for docs/)")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    args = parser.parse_args(argv)

    from playwright.sync_api import sync_playwright

    width, height = (int(v) for v in args.size.lower().split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    if (args.url is None) == (args.rrd is None):
        parser.error("give a recording or --url")
    if args.url is None:
        view, url = start_view(args.rrd, args.port, args.grpc_port)
        print(f"viewer address printed by rover view: {url}")
    else:
        view, url = None, args.url
    shots: list[Path] = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS, headless=True)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            time.sleep(args.wait)
            for xy in args.click:
                x, y = (float(v) for v in xy.split(","))
                page.mouse.click(x, y)
                time.sleep(2)
            first = args.out / f"{args.name}.png"
            page.screenshot(path=str(first))
            shots.append(first)
            for i in range(args.repeat):
                time.sleep(args.every or 10.0)
                shot = args.out / f"{args.name}-{i + 1}.png"
                page.screenshot(path=str(shot))
                shots.append(shot)
            ruler_y = args.ruler if args.ruler is not None else height - TIME_SLIDER["y_from_bottom"]
            for fraction in args.scrub:
                drag_time_cursor(page, width, fraction, ruler_y)
                time.sleep(3)
                shot = args.out / f"{args.name}-t{round(100 * fraction):03d}.png"
                page.screenshot(path=str(shot))
                shots.append(shot)
            browser.close()
    finally:
        left: list[str] = []
        if view is not None:
            left = stop_view(view, args.port)
    for shot in shots:
        if args.max_width:
            shrink(shot, args.max_width)
        print(f"wrote {shot} ({shot.stat().st_size // 1024} KiB)")
    return 0 if not left else 1


def shrink(path: Path, max_width: int) -> None:
    """Scale a PNG down to ``max_width`` pixels wide and store it with a 256-colour palette."""
    from PIL import Image

    with Image.open(path) as im:
        im = im.convert("RGB")
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)), Image.Resampling.LANCZOS)
        im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def stop_view(view: subprocess.Popen[str], port: int) -> list[str]:
    """SIGTERM ``rover view`` and return the viewer processes still running after it."""
    view.send_signal(signal.SIGTERM)
    try:
        code = view.wait(timeout=15)
    except subprocess.TimeoutExpired:
        view.kill()
        code = view.wait()
    time.sleep(1)
    left = leftover_processes(f"--web-viewer-port {port}")
    print(f"rover view stopped by SIGTERM: exit {code}; viewer processes left: {len(left)}")
    for line in left:
        print(f"  left running: {line}")
    return left


if __name__ == "__main__":
    sys.exit(main())

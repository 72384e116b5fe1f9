"""Screenshots of a recording's Rerun view, as a person sees it: the native viewer, headless.

    .venv/bin/python benchmarks/screenshot_view.py VIEW.rrd --out docs/figures/view [--time 20]
        [--tabs] [--view 'crane'] [--port 9877]

Rerun's viewer runs headless (`rerun.Viewer.spawn(headless=True)`, no window, no X server) and renders
with whatever wgpu adapter the machine has: on a machine without a GPU, Mesa's lavapipe (Debian:
`apt-get install mesa-vulkan-drivers`). The script opens the .rrd with its own blueprint, pauses the
time cursor at `--time` seconds of sim_time (default: the end of the run), and writes OUT.png (the whole
viewer, as the blueprint opens it), with --tabs OUT-TAB.png for every tab of the blueprint's tab
containers (the viewer again, with that tab active), and OUT-NAME.png for every visible view whose
name contains one of the `--view` strings, each resized
to at most `--max-width` pixels wide (Pillow) to keep the repository's figures small. The viewer it
starts is its own child, on a loopback port, ended by `Viewer.quit()` whatever happens.
Not a unit test: it needs a working (software) graphics adapter, and takes ~10-30 s on a shared machine.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import rerun as rr

from hybridlab.view.rerun_view import viewer_executable

SETTLE = 6.0  # s the viewer gets to load and lay out the recording before the first screenshot
ATTEMPTS = 4  # a software rasterizer on a busy machine can miss the viewer's 15 s deadline


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40]


def _shrink(src: Path, dst: Path, max_width: int) -> None:
    from PIL import Image

    with Image.open(src) as shot:
        im = shot.convert("RGB")
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)), Image.Resampling.LANCZOS)
        im.quantize(colors=128).save(dst, optimize=True)  # a screenshot has few colours


def _screenshot(viewer: rr.Viewer, path: Path, view_id: object = None) -> None:
    for attempt in range(ATTEMPTS):
        try:
            viewer.save_screenshot(str(path), view_id=view_id)  # type: ignore[arg-type]
            return
        except TimeoutError:
            if attempt == ATTEMPTS - 1:
                raise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rrd", type=Path, help="the .rrd to show (hybridlab view FILE --save OUT.rrd)")
    ap.add_argument("--out", type=Path, required=True, help="OUT: writes OUT.png and OUT-VIEW.png")
    ap.add_argument("--time", type=float, help="sim_time of the time cursor [s] (default: the end)")
    ap.add_argument("--tabs", action="store_true", help="also shoot the viewer with each tab active")
    ap.add_argument("--tab", action="append", default=[], help="only the tabs whose name has this (--tabs)")
    ap.add_argument("--view", action="append", default=[], help="also shoot views whose name has this")
    ap.add_argument("--max-width", type=int, default=1400, help="of the saved PNGs [px] (1400)")
    ap.add_argument("--port", type=int, default=9877, help="loopback port of the headless viewer (9877)")
    args = ap.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    viewer = rr.Viewer.spawn(
        headless=True, port=args.port, hide_welcome_screen=True, executable_path=viewer_executable()
    )
    try:
        viewer.open(str(args.rrd.resolve()))
        time.sleep(SETTLE)
        state = viewer.get_state()
        (recording,) = [r for r in state.recordings if r.store_id == state.active_recording]
        sim = {t.name: t for t in recording.timelines}["sim_time"]
        at = args.time if args.time is not None else (sim.end or 0) / 1e9
        viewer.set_time("sim_time", duration=at, play_state="paused")
        time.sleep(1.0)
        with tempfile.TemporaryDirectory() as tmp:

            def shoot(dst: Path, view_id: object = None) -> None:
                raw = Path(tmp) / "shot.png"
                _screenshot(viewer, raw, view_id)
                _shrink(raw, dst, args.max_width)
                print(f"wrote {dst} ({dst.stat().st_size / 1024:.0f} KiB)")

            shoot(args.out.with_suffix(".png"))
            for view in state.views:
                if view.visible and any(w.lower() in view.name.lower() for w in args.view):
                    shoot(args.out.with_name(f"{args.out.name}-{_slug(view.name)}.png"), view.view_id)
            if args.tabs:
                layout = viewer.get_blueprint().blueprint
                for path, parts in layout.items():
                    box = parts.get("ContainerBlueprint", {})
                    if box.get("container_kind") != "Tabs":
                        continue
                    for tab in box.get("contents", []):
                        name = layout.get(tab, {}).get("ContainerBlueprint", {}).get("display_name", tab)
                        if args.tab and not any(w.lower() in name.lower() for w in args.tab):
                            continue
                        viewer.set_blueprint(
                            {path: {"ContainerBlueprint": {"active_tab": tab}}},
                            of="recording",
                            mode="partial",
                        )
                        time.sleep(1.0)
                        shoot(args.out.with_name(f"{args.out.name}-tab-{_slug(name)}.png"))
    finally:
        viewer.quit()
    return 0


if __name__ == "__main__":
    sys.exit(main())

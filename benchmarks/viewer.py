"""Size and opening time of the viewer page in headless Chromium (targets: 5 MB, 3 s).

    python -m benchmarks.viewer [--repeats 3] [--large-samples 20] [--screenshot PNG]
        [--page FILE.html]

Cases: the paper's metric flock (100 agents, 8 s, recorded at every sample
interval; target: page < 5 MB, open < 3 s) and a 3,000-agent flock (drawn
subsampled to 1,000 agents; target: usable, i.e. it opens and a slider step
redraws in well under a second). "Open" is the page's own time from navigation
start to its first complete drawing (flockViewer.timing.ready_ms); "step" is
the time of one setFrame (the slider's handler) to the next frame. Each is the
median of --repeats fresh page loads in one browser. Print the load average
beside the numbers: on a busy 2-core machine the software WebGL is slower.

--page FILE.html only opens that page and takes the screenshot (used for
docs/figures/viewer.png).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from flock_env.params import MetricParams
from flock_env.record import record_episode
from flock_env.viewer import write_page
from tests.browser import chromium, move_slider, open_viewer, why_no_browser


def _measure(context, page_path: Path, repeats: int) -> tuple[float, float]:
    opens, steps = [], []
    for _ in range(repeats):
        page, errors, seconds = open_viewer(context, page_path)
        if errors:
            raise RuntimeError(f"{page_path.name}: console errors {errors}")
        opens.append(seconds)
        ms = page.evaluate(
            "(async () => { const t = performance.now(); await window.flockViewer.setFrame(7);"
            " return performance.now() - t; })()"
        )
        steps.append(ms / 1000.0)
        page.close()
    return statistics.median(opens), statistics.median(steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--large-samples", type=int, default=20,
                    help="samples (0.1 s each) of the 3,000-agent episode (20)")  # fmt: skip
    ap.add_argument("--screenshot", default=None, help="save a screenshot of the first case")
    ap.add_argument("--page", default=None, help="only open this page (and screenshot it)")
    ap.add_argument("--frame", type=int, default=40, help="slider position of the screenshot")
    ap.add_argument("--zoom", action="store_true", help="tick the page's zoom box first")
    args = ap.parse_args()
    reason = why_no_browser()
    if reason:
        raise SystemExit(f"benchmarks.viewer: {reason}")
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (1, 5 min)")
    with chromium() as context:
        if args.page:
            page, errors, seconds = open_viewer(context, args.page)
            if args.zoom:
                page.check("#zoom")
            move_slider(page, args.frame)
            page.wait_for_timeout(300)
            if args.screenshot:
                page.screenshot(path=args.screenshot)
            print(f"{args.page}: open {seconds:.2f} s, errors {errors}")
            return
        tmp = Path(tempfile.mkdtemp(prefix="flock-viewer-bench-"))
        cases = [
            ("100 agents, 8 s, every sample", MetricParams(), 1),
            (f"3000 agents, {args.large_samples / 10:g} s, every sample",
             MetricParams(n_agents=3000, n_samples=args.large_samples), 1),
        ]  # fmt: skip
        for k, (name, params, flocks) in enumerate(cases):
            t0 = time.perf_counter()
            rec = record_episode(params, (0.19, 0.895, 1.0), list(range(flocks)))
            t_rec = time.perf_counter() - t0
            t0 = time.perf_counter()
            path = write_page(rec, tmp / f"case{k}.html")
            t_page = time.perf_counter() - t0
            size = path.stat().st_size / 1e6
            opened, step = _measure(context, path, args.repeats)
            print(f"{name}: page {size:.2f} MB, open {opened:.2f} s, slider step {step:.3f} s "
                  f"(recording {t_rec:.1f} s, page build {t_page:.1f} s)")  # fmt: skip
            if k == 0 and args.screenshot:
                page, _, _ = open_viewer(context, path)
                move_slider(page, args.frame)
                page.screenshot(path=args.screenshot)
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (1, 5 min)")


if __name__ == "__main__":
    main()

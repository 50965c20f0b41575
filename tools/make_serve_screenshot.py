"""The README's screenshot of ``gcsplan serve``: docs/serve.png.

    python tools/make_serve_screenshot.py [--mission missions/uav-route.yaml] [--wind 6@250] [-o docs/serve.png]

Starts ``gcsplan serve`` on a free port with the graticule base map (offline, so the picture is the same on
every machine), opens the page in headless Chromium (``$GCSPLAN_CHROMIUM`` or PATH, driven by Playwright), sets
the wind, waits for the plan and saves a 1280x800 screenshot.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
from bench_serve import CHROMIUM_ARGS, chromium_path, open_page, serve_process  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="missions/uav-route.yaml")
    ap.add_argument("--wind", default="6@250", help="SPEED@FROM set on the page before the picture ('' for none)")
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "serve.png")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        print("make_serve_screenshot: no chromium (GCSPLAN_CHROMIUM or PATH)", file=sys.stderr)
        return 1
    with serve_process(args.mission, "--tiles-url", "none") as url, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            page = open_page(browser, url)
            if args.wind:
                speed, src = (float(v) for v in args.wind.split("@"))
                count = page.evaluate("window.gcsplan.planCount")
                page.evaluate(f"window.gcsplan.doc.wind = {{speed_m_s: {speed}, from_deg: {src}}}")
                page.evaluate("window.gcsplan.replan()")
                page.wait_for_function(f"window.gcsplan.planCount > {count} && !window.gcsplan.inFlight",
                                       timeout=60_000)
            page.wait_for_timeout(300)
            if not page.evaluate("window.gcsplan.lastPlan.solved"):
                print(f"make_serve_screenshot: the plan failed: {page.evaluate('window.gcsplan.lastError')}",
                      file=sys.stderr)
                return 1
            page.screenshot(path=str(args.output))
        finally:
            browser.close()
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

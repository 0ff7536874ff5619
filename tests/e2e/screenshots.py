"""Take the README's screenshots of a running Montage server (not a test).

    python tests/e2e/screenshots.py --url http://127.0.0.1:8000 --job 3 --compare 4 \
        --out docs/screenshots [--live-design 1]

``--job`` is a planned job (the pavilion), ``--compare`` a second plan of the same design for
the side-by-side view; ``--live-design`` starts a job of that design, photographs its review
while it runs, and cancels it. Chromium is Debian's (``/usr/bin/chromium``).
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path
from typing import Any

import httpx
from browser import CHROMIUM, CHROMIUM_ARGS
from playwright.sync_api import sync_playwright

log = logging.getLogger("screenshots")

#: Seconds software WebGL gets to draw a big scene before a screenshot.
DRAW_SECONDS = 6.0


def _quiet(page: Any) -> None:
    """Close viser's "software WebGL" notice, which would cover the scene."""
    close = page.locator(".mantine-Notification-closeButton").first
    try:
        close.wait_for(timeout=15_000)
        close.click(timeout=5_000)
        close.wait_for(state="detached", timeout=10_000)
    except Exception:
        log.info("no notice to close")


def _number(page: Any, index: int, value: int) -> None:
    """Type a value into the review panel's n-th number field (0: step, 1: motion %)."""
    box = page.locator(".mantine-NumberInput-input").nth(index)
    box.fill(str(value))
    box.press("Enter")


def _review(page: Any, url: str, ready: str) -> None:
    page.goto(url)
    page.get_by_text(ready).first.wait_for(timeout=180_000)
    time.sleep(2)
    _quiet(page)


def main() -> None:
    """Take the screenshots."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", required=True)
    p.add_argument("--job", type=int, required=True)
    p.add_argument("--compare", type=int)
    p.add_argument("--live-design", type=int)
    p.add_argument("--step", type=int, default=120, help="step shown mid-construction")
    p.add_argument("--out", type=Path, default=Path("docs/screenshots"))
    args = p.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    url = args.url.rstrip("/")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.set_default_timeout(180_000)

        _review(page, f"{url}/viser/jobs/{args.job}/", "steps")
        time.sleep(DRAW_SECONDS)
        page.screenshot(path=str(out / "review-plan.png"))
        log.info("review-plan.png")

        _number(page, 0, args.step)
        page.get_by_text(f"Placed {args.step} /").first.wait_for()
        _number(page, 1, 72)
        time.sleep(DRAW_SECONDS)
        page.screenshot(path=str(out / "review-step.png"))
        log.info("review-step.png")
        page.get_by_role("button", name="Look at this step").click()
        time.sleep(DRAW_SECONDS)
        page.screenshot(path=str(out / "review-close-up.png"))
        log.info("review-close-up.png")

        page.get_by_label("Colour by").click()
        page.get_by_role("option", name="ψ after the step").click()
        _number(page, 0, 100_000)
        time.sleep(DRAW_SECONDS)
        page.screenshot(path=str(out / "review-psi.png"))
        log.info("review-psi.png")

        if args.compare:
            _review(page, f"{url}/viser/jobs/{args.job},{args.compare}/", "B: ")
            _number(page, 0, args.step)
            time.sleep(DRAW_SECONDS)
            page.screenshot(path=str(out / "review-compare.png"))
            log.info("review-compare.png")

        for name, path in (("job.png", f"/jobs/{args.job}"), ("plan.png", f"/plans/{args.job}")):
            page.goto(url + path)
            time.sleep(4)
            page.screenshot(path=str(out / name))
            log.info(name)
        page.goto(url + "/")
        time.sleep(3)
        page.screenshot(path=str(out / "designs-and-jobs.png"))

        if args.live_design:
            with httpx.Client(base_url=url, timeout=60) as c:
                job = c.post(
                    "/api/jobs", json={"design_id": args.live_design, "params": {"paths": False}}
                ).json()["id"]
                try:
                    _review(page, f"{url}/viser/jobs/{job}/", "current n_h")
                    deadline = time.monotonic() + 600
                    while time.monotonic() < deadline:
                        placed = c.get(f"/api/jobs/{job}").json()["progress"]["placed"]
                        if placed >= 40:
                            break
                        time.sleep(5)
                    time.sleep(DRAW_SECONDS)
                    page.screenshot(path=str(out / "review-live.png"))
                    log.info("review-live.png")
                    page.goto(f"{url}/jobs/{job}")
                    time.sleep(4)
                    page.screenshot(path=str(out / "job-live.png"))
                finally:
                    c.post(f"/api/jobs/{job}/cancel")
        browser.close()


if __name__ == "__main__":
    main()

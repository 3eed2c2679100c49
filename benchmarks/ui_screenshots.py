"""The README's two screenshots of the live page: the articulated object mid-replan after a joint was
dragged, and blocksworld as a list of atoms. Needs chromium and the ui-test extra.

    python benchmarks/ui_screenshots.py [--out docs]
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from playwright.sync_api import sync_playwright

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "serve", "--port", str(port)])
    url = f"http://127.0.0.1:{port}"
    while True:
        try:
            if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                break
        except httpx.TransportError:
            time.sleep(0.2)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": 1300, "height": 820})
            page.goto(url + "/ui/?speed=0.5&seed=5")
            page.wait_for_function("document.getElementById('executing').textContent !== '-'", timeout=30_000)
            page.wait_for_timeout(1500)
            box = page.locator("circle[data-joint=joint2]").bounding_box()
            page.mouse.move(box["x"] + 12, box["y"] + 12)
            page.mouse.down()
            page.mouse.move(box["x"] + 60, box["y"] - 90, steps=8)
            page.mouse.up()
            page.wait_for_function("parseInt(document.getElementById('counter-replans').textContent) >= 1",
                                   timeout=60_000)
            page.wait_for_timeout(1200)
            page.screenshot(path=str(Path(args.out) / "ui_joint_bar.png"))
            page = browser.new_page(viewport={"width": 1300, "height": 820})
            page.goto(url + "/ui/?domain=blocksworld&speed=0.5&seed=2")
            page.wait_for_function("document.getElementById('executing').textContent !== '-'", timeout=30_000)
            page.wait_for_timeout(2500)
            page.screenshot(path=str(Path(args.out) / "ui_blocksworld.png"))
            browser.close()
    finally:
        server.terminate()
        server.wait()
    print(f"wrote {args.out}/ui_joint_bar.png and {args.out}/ui_blocksworld.png")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Opens a page of `rescue-sim ... --web` in headless Chromium and screenshots it.

Used by tests/web_viewer.rs (run by scripts/test.sh, after scripts/ensure-browser.sh). Chromium
is Debian's, driven by Selenium through Debian's ChromeDriver; WebGL runs on SwiftShader (no GPU
here). Every host but the loopback is unreachable (the viewer's page asks for a web font).

  viewer: polls screenshots until the Rerun viewer has drawn the building (the map's inflated
          band and walls cover a share of the 2D view), capped by --timeout; exit 0 when it
          has, 1 when not.
  page:   checks the study page: its summary table has rows, its plots loaded, its recording
          links point into the web viewer; prints what it found as JSON, screenshots the page,
          then opens the first recording's link and polls as `viewer` does.
"""
import argparse
import json
import struct
import sys
import time
import zlib

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By


def browser(width, height):
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for a in [
        "--headless=new",
        "--no-sandbox",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-quic",
        "--disable-dev-shm-usage",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
        f"--window-size={width},{height}",
    ]:
        o.add_argument(a)
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


def decode_png(data):
    """(width, height, rows of RGB tuples) of an 8-bit RGB or RGBA PNG, without Pillow."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w, h, ctype = 8, b"", 0, 0, 0
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype in (2, 6), "8-bit RGB(A) only"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    bpp = 4 if ctype == 6 else 3
    raw, stride, prev, rows, i = zlib.decompress(idat), w * bpp, bytearray(w * bpp), [], 0
    for _ in range(h):
        f, line = raw[i], bytearray(raw[i + 1 : i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[k : k + 3]) for k in range(0, stride, bpp)])
        prev = line
    return w, h, rows


def building_shares(png):
    """The shares of the 2D view's pixels (the left two thirds, below the top bar, above the
    event log) in the map's colours as rescue-sim logs them: the inflated band's cyan
    (196, 255, 255) and the walls' black. A page still loading, or a viewer without the map,
    has neither."""
    w, h, rows = decode_png(png)
    cyan = black = n = 0
    for y in range(int(0.07 * h), int(0.70 * h), 3):
        for (r, g, b) in rows[y][: int(0.66 * w) : 3]:
            n += 1
            if 180 <= r <= 215 and g >= 240 and b >= 240:
                cyan += 1
            elif r < 30 and g < 30 and b < 30:
                black += 1
    return cyan / max(n, 1), black / max(n, 1)


def poll_viewer(d, out, timeout, share):
    start = time.time()
    while True:
        time.sleep(2)
        png = d.get_screenshot_as_png()
        cyan, black = building_shares(png)
        with open(out, "wb") as f:
            f.write(png)
        waited = time.time() - start
        drawn = cyan >= share and black >= share
        if drawn or waited > timeout:
            print(json.dumps({"drawn": drawn, "after_s": round(waited, 1),
                              "cyan_share": round(cyan, 3), "black_share": round(black, 3)}))
            return 0 if drawn else 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["viewer", "page"])
    ap.add_argument("url")
    ap.add_argument("out", help="screenshot PNG (page mode: the page; OUT-viewer.png the recording)")
    ap.add_argument("--timeout", type=float, default=150)
    ap.add_argument("--share", type=float, default=0.02, help="share of each map colour that counts as drawn")
    ap.add_argument("--size", default="1600x900")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    d = browser(w, h)
    try:
        d.set_page_load_timeout(60)
        d.get(a.url)
        if a.mode == "viewer":
            return poll_viewer(d, a.out, a.timeout, a.share)
        time.sleep(1)
        found = {
            "title": d.title,
            "summary_rows": len(d.find_elements(By.CSS_SELECTOR, "#summary tbody tr")),
            "plots_loaded": d.execute_script(
                "return [...document.images].filter(i => i.complete && i.naturalWidth > 0).length"
            ),
            "plots": len(d.find_elements(By.TAG_NAME, "img")),
            "recording_links": [a.get_attribute("href") for a in d.find_elements(By.CSS_SELECTOR, "a.rrd")],
        }
        d.get_screenshot_as_file(a.out)
        print(json.dumps(found))
        if not found["recording_links"]:
            return 0
        d.get(found["recording_links"][0])
        return poll_viewer(d, a.out.replace(".png", "-viewer.png"), a.timeout, a.share)
    finally:
        d.quit()


if __name__ == "__main__":
    sys.exit(main())

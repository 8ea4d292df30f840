"""Checks of a rendered report shared by the report and pipeline tests: the PDF's page count,
every figure on its page, no text outside its page (pdftotext, pdftoppm), the HTML in Chromium.

Locally a missing program skips the check and says how to install it; in CI (``CI`` set, where
.ci/run installs Chromium and poppler-utils) it fails, so the browser check cannot silently
stop running."""

import os
import re
import shutil
import subprocess

import pytest

INSTALL = "Debian: apt-get install chromium poppler-utils (.ci/run does it in CI)"


def require(*programs):
    missing = [p for p in programs if shutil.which(p) is None]
    if missing:
        message = f"needs {', '.join(missing)} ({INSTALL})"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


def not_blank(png) -> bool:
    import matplotlib.image

    pixels = matplotlib.image.imread(png)[..., :3]
    return float(pixels.std()) > 0.02 and float((pixels.mean(axis=2) < 0.5).mean()) > 0.001


def page_count(pdf) -> int:
    info = subprocess.run(["pdfinfo", str(pdf)], check=True, capture_output=True, text=True, timeout=60).stdout
    return int(re.search(r"^Pages:\s+(\d+)", info, re.M)[1])


def words(pdf):
    """(page, page width, page height, word, xmin, ymin, xmax, ymax) of every word (pdftotext -bbox)."""
    out = subprocess.run(["pdftotext", "-bbox", str(pdf), "-"], check=True, capture_output=True, text=True,
                         timeout=120).stdout
    found, page, size = [], 0, (0.0, 0.0)
    for line in out.splitlines():
        if "<page " in line:
            page += 1
            size = tuple(float(v) for v in re.search(r'width="([\d.]+)" height="([\d.]+)"', line).groups())
        m = re.search(r'xMin="([\d.-]+)" yMin="([\d.-]+)" xMax="([\d.-]+)" yMax="([\d.-]+)">(.*)</word>', line)
        if m:
            found.append((page, *size, m[5], *(float(m[i]) for i in range(1, 5))))
    return found


def check_pdf(pdf, index, tmp_path):
    """Page count, every page drawn, every figure and caption on its page, no text off its page."""
    require("pdfinfo", "pdftotext", "pdftoppm")
    assert page_count(pdf) == index["pages"]
    subprocess.run(["pdftoppm", "-png", "-r", "20", str(pdf), str(tmp_path / "p")], check=True,
                   capture_output=True, timeout=300)
    pngs = sorted(tmp_path.glob("p-*.png"))
    assert len(pngs) == index["pages"] and all(not_blank(p) for p in pngs)
    text = words(pdf)
    outside = [w for w in text if w[4] < 0 or w[5] < 0 or w[6] > w[1] + 0.5 or w[7] > w[2] + 0.5]
    assert not outside, f"text outside its page: {outside[:5]}"
    by_page = {}
    for w in text:
        by_page.setdefault(w[0], []).append(w[3])
    for section in index["sections"]:
        for key in section["figures"]:
            page = section["figure_pages"][key]
            number = section["numbers"][key]
            page_words = by_page.get(page, [])
            # the caption and the figure's own text (its axis labels, drawn as text) on that page
            assert f"{number}:" in page_words and "Figure" in page_words, (key, page)
    figure_text = sum(1 for w in text if w[3] in ("(rad/s)", "(deg)", "iteration", "time"))
    assert figure_text >= sum(len(s["figures"]) for s in index["sections"])


def check_html_in_chromium(html, tmp_path, height=3000):
    require("chromium")
    shot = tmp_path / "html.png"
    subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", f"--window-size=1100,{height}",
                    html.as_uri()], check=True, capture_output=True, timeout=180)
    assert not_blank(shot)

"""``snakemake --report``: the report opens in headless Chromium, every image in it loads, no console errors.

The Snakemake report is a single-page (React) app with every result embedded as a
data URI in the global ``results`` (path -> name, labels, mime_type, data_uri, ...)
and ``categories`` (category -> subcategory -> paths), rendered lazily: a figure
shows only once its category, subcategory and row ("eye" button) are clicked. The
test clicks through the menu the way a reader would: the general pages (Workflow,
Statistics, About), every category and subcategory, and the eye of every row; each
time it waits for every ``<img>`` on the page and checks ``naturalWidth > 0``. The
app shows PNG, JPEG and SVG in its panel (each must have been shown by its eye
button) and offers other files, GIF animations included, as download links (each
image among them must be offered). Then every image the report holds must decode in
the browser to the size of the file the run wrote, be that file byte for byte, and
the file must decode whole; and every PNG/GIF the run wrote under
``results/*/{figures,animations}`` must be in the report.

The run: the smoke overlay (tests/config/smoke.yaml) on the ``walk`` experiment's
outputs (figures, animations, metrics, artefacts: every kind of report item), which
keeps the file within about 60 s on two cores (the whole smoke DAG takes minutes).
``TDBN_REPORT_EXPERIMENTS=all`` (or ``walk,three_motions``) widens it;
``TDBN_REPORT_WORKDIR=DIR`` reports on a finished run in DIR (made with the smoke
overlay; the same experiments) without running the pipeline.
"""

from __future__ import annotations

import base64
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image, ImageSequence

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "tests" / "config" / "smoke.yaml"

pytestmark = pytest.mark.slow


def _snakemake(workdir: Path, cmu_root: Path, targets: list[str], *args: str) -> subprocess.CompletedProcess:
    # targets first: --configfile takes every word after it
    command = [sys.executable, "-m", "snakemake", *targets, "-s", str(REPO / "Snakefile"), "-d", str(workdir),
               "--cores", "2", *args, "--configfile", str(REPO / "config.yaml"), str(SMOKE)]
    env = {**os.environ, "TDBN_CMU_ROOT": str(cmu_root), "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)
    if result.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} ({len(targets)} targets) failed ({result.returncode}):\n"
                             f"{result.stdout[-3000:]}\n{result.stderr[-5000:]}")
    return result


def _targets(workdir: Path, cmu_root: Path, experiments: str) -> list[str]:
    """The DAG's files of the chosen experiments (``all``: the default target)."""
    if experiments == "all":
        return []
    chosen = [e.strip() for e in experiments.split(",") if e.strip()]
    summary = _snakemake(workdir, cmu_root, [], "--summary").stdout.splitlines()
    files = [line.split("\t")[0] for line in summary[1:] if "\t" in line]
    targets = [f for f in files if any(f.startswith(f"results/{e}/") for e in chosen)]
    assert targets, f"no outputs of {chosen} in the DAG:\n" + "\n".join(summary[:20])
    return targets


@pytest.fixture(scope="module")
def chromium() -> str:
    """The Chromium binary, checked before any pipeline run: skip without it (fail under CI)."""
    from browser import chromium_or_skip

    return chromium_or_skip()


@pytest.fixture(scope="module")
def report(tmp_path_factory, cmu_root) -> Path:
    existing = os.environ.get("TDBN_REPORT_WORKDIR")
    experiments = os.environ.get("TDBN_REPORT_EXPERIMENTS", "walk")
    workdir = Path(existing).resolve() if existing else tmp_path_factory.mktemp("report_run")
    targets = _targets(workdir, cmu_root, experiments)
    if not existing:
        start = time.monotonic()
        _snakemake(workdir, cmu_root, targets, "--quiet", "all")
        print(f"\nsmoke run of {len(targets) or 'all'} targets ({experiments}): {time.monotonic() - start:.1f} s")
    path = workdir / "report.html"
    start = time.monotonic()
    _snakemake(workdir, cmu_root, targets, "--report", str(path))
    print(f"snakemake --report: {time.monotonic() - start:.1f} s, {path.stat().st_size / 1e6:.1f} MB")
    return path


# JavaScript run in the page ------------------------------------------------------------

WAIT_FOR_IMAGES = """
(async () => {
  const images = Array.from(document.images);
  await Promise.all(images.map(img => img.complete ? null : new Promise(done => {
    img.addEventListener('load', done, {once: true});
    img.addEventListener('error', done, {once: true});
    setTimeout(done, 10000);
  })));
  return images.map(img => ({src: img.currentSrc.slice(0, 60), complete: img.complete,
                             width: img.naturalWidth, height: img.naturalHeight}));
})()
"""

# [naturalWidth, naturalHeight] of the <img> showing the selected result once it is complete
# (loaded or failed), else null.
SHOWN = """
(() => {
  const path = app.state.resultPath, result = path && results[path];
  const img = result && Array.from(document.images).find(i => i.src === result.data_uri);
  return img && img.complete ? [img.naturalWidth, img.naturalHeight] : null;
})()
"""

# The mime types the report shows in its panel (AbstractViewManager); others are download links.
INLINE = ("image/svg+xml", "image/png", "image/jpeg")

# path -> [naturalWidth, naturalHeight] of every image result, decoded from its data URI.
DECODE = """
(async () => {
  const sizes = {};
  for (const [path, result] of Object.entries(results)) {
    if (!(result.mime_type || '').startsWith('image/')) continue;
    const img = new Image();
    img.src = result.data_uri;
    try { await img.decode(); } catch (error) { sizes[path] = [0, 0]; continue; }
    sizes[path] = [img.naturalWidth, img.naturalHeight];
  }
  return sizes;
})()
"""

NAV_LINKS = "Array.from(document.querySelectorAll('a')).filter(a => a.offsetParent !== null)" \
            ".map(a => a.textContent.trim())"


def _click_link(page, text: str) -> None:
    """Click the visible link whose text is ``text``."""
    index = page.evaluate(
        f"Array.from(document.querySelectorAll('a')).findIndex(a => a.offsetParent !== null && "
        f"a.textContent.trim() === {json.dumps(text)})")
    assert index >= 0, f"no link {text!r} among {page.evaluate(NAV_LINKS)}"
    page.evaluate(f"document.querySelectorAll('a')[{index}].setAttribute('data-test-click', '1')")
    page.click("a[data-test-click='1']")
    page.evaluate("document.querySelector(\"a[data-test-click='1']\")?.removeAttribute('data-test-click')")


def _settle(page, seconds: float = 0.15) -> None:
    time.sleep(seconds)  # React re-renders asynchronously after a click


def _check_images(page, where: str) -> list[dict]:
    images = page.evaluate(WAIT_FOR_IMAGES, await_promise=True, timeout=30)
    broken = [img for img in images if not img["complete"] or img["width"] <= 0]
    assert not broken, f"{where}: images that did not load: {broken}"
    return images


def _eye_buttons(page) -> int:
    """Mark the eye button of every row of the visible results table; return how many."""
    return page.evaluate("""
      (() => {
        let n = 0;
        for (const row of document.querySelectorAll('tbody tr')) {
          const links = row.querySelectorAll('a');
          if (!links.length || row.offsetParent === null) continue;
          links[0].setAttribute('data-eye', String(n++));
        }
        return n;
      })()""")


def test_report_renders_and_every_image_loads(chromium, report, tmp_path):
    from browser import Browser
    workdir = report.parent
    start = time.monotonic()
    with Browser(tmp_path, chromium) as browser:
        browser.send("Browser.setDownloadBehavior", {"behavior": "deny"})
        page = browser.new_page(1400, 1000)
        page.navigate(report.as_uri(), timeout=60)
        page.wait_for("document.querySelector('#loading-screen') && "
                      "getComputedStyle(document.querySelector('#loading-screen')).display === 'none' && "
                      "document.querySelectorAll('#app a').length > 3", timeout=30)
        results = page.evaluate(
            "Object.fromEntries(Object.entries(results).map(([p, r]) => [p, {mime: r.mime_type, name: r.name}]))")
        categories = page.evaluate("categories")
        assert results, "the report holds no results"
        images = {p for p, r in results.items() if (r["mime"] or "").startswith("image/")}
        inline = {p for p in images if results[p]["mime"] in INLINE}
        assert images, f"the report holds no images: {sorted(results)}"
        _check_images(page, "start page")

        # The general pages.
        for name in ("Workflow", "Statistics", "About"):
            page.evaluate("app.setView({navbarMode: 'menu', category: undefined, subcategory: undefined})")
            _settle(page)
            if name in page.evaluate(NAV_LINKS):
                _click_link(page, name)
                _settle(page, 0.5)
                _check_images(page, name)

        # Every category, subcategory and row, by clicking.
        shown: dict[str, tuple[int, int]] = {}  # inline images, as the panel shows them
        offered: set[str] = set()  # images the report offers as a download link (e.g. GIF)
        rows = 0
        for category, subcategories in categories.items():
            page.evaluate("app.setView({navbarMode: 'menu', category: undefined, subcategory: undefined})")
            _settle(page)
            if len(categories) > 1:
                _click_link(page, category)
                _settle(page)
            for subcategory in subcategories:
                if len(subcategories) > 1:
                    if subcategory not in page.evaluate(NAV_LINKS):
                        _click_link(page, category)  # back to the category's list
                        _settle(page)
                    _click_link(page, subcategory)
                    _settle(page)
                n_rows = _eye_buttons(page)
                assert n_rows >= 1, f"{category}/{subcategory}: no rows shown"
                rows += n_rows
                for row in range(n_rows):
                    _eye_buttons(page)
                    href = page.evaluate(f"document.querySelector(\"a[data-eye='{row}']\").getAttribute('href')")
                    if href != "#":  # a download link, not a view: find which result it is
                        offered |= {p for p in images if page.evaluate(f"results[{json.dumps(p)}].data_uri") == href}
                        continue
                    page.evaluate("app.setView({content: 'rulegraph'})")  # so a stale image cannot pass
                    page.click(f"a[data-eye='{row}']")
                    page.wait_for("app.state.content !== 'rulegraph'", timeout=10)
                    path = page.evaluate("app.state.resultPath || null")
                    if page.evaluate("app.state.content") == "img":
                        shown[path] = tuple(page.wait_for(SHOWN, timeout=10))
                        _check_images(page, f"{category}/{subcategory} row {row}: {path}")
                        assert shown[path][0] > 0, f"{path}: the panel's image did not load"
                    else:
                        _settle(page, 0.3)
                        _check_images(page, f"{category}/{subcategory} row {row}: {path}")
            page.evaluate("app.setView({content: 'rulegraph'})")

        missing = sorted(inline - set(shown))
        assert not missing, f"inline images no eye button showed: {missing}"
        assert images <= set(shown) | offered, f"images neither shown nor offered: {sorted(images - set(shown) - offered)}"

        # Every image the report holds: the browser decodes it to the size of the file the run wrote,
        # the report embeds that file byte for byte, and the file decodes whole (a truncated PNG
        # still has a naturalWidth: its header gives the size).
        decoded = page.evaluate(DECODE, await_promise=True, timeout=60)
        for path in sorted(images):
            on_disk = workdir / path
            assert on_disk.is_file(), f"{path}: in the report, not on disk"
            data_uri = page.evaluate(f"results[{json.dumps(path)}].data_uri", timeout=60)
            header, _, payload = data_uri.partition(",")
            assert header.endswith(";base64"), f"{path}: data URI {header}"
            assert base64.b64decode(payload) == on_disk.read_bytes(), f"{path}: the report embeds other bytes"
            with Image.open(on_disk) as image:
                size = image.size
                try:
                    for _ in ImageSequence.Iterator(image):  # every frame of a GIF
                        image.load()
                except (OSError, SyntaxError) as exc:
                    raise AssertionError(f"{path}: does not decode: {exc}") from exc
            assert tuple(decoded[path]) == size, f"{path}: decoded {decoded[path]} in the browser, file {size}"
            if path in shown:
                assert shown[path] == size, f"{path}: shown {shown[path]}, file {size}"
        # Every figure and animation of the run is in the report.
        written = {str(p.relative_to(workdir)) for p in (workdir / "results").rglob("*")
                   if p.suffix in (".png", ".gif") and ("figures" in p.parts or "animations" in p.parts)}
        assert written <= images, f"not in the report: {sorted(written - images)}"

        assert page.console_errors == [], page.console_errors
        assert page.failed_requests == [], page.failed_requests
        print(f"\nreport {report.name}: {len(results)} results in {len(categories)} categories, {rows} rows; "
              f"{len(images)} images: {len(shown)} shown by their eye button ({', '.join(sorted(Path(p).name for p in shown))}), "
              f"{len(offered)} offered as downloads ({', '.join(sorted(Path(p).name for p in offered))}); "
              f"all decode to their file's size; no console errors; browser part {time.monotonic() - start:.1f} s")

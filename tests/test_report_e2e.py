"""End to end: ``python -m compare run`` on two small scenes with ``--quick`` (real renderers).

The browser test (headless Chromium through the DevTools protocol) shares the same run.

One cold run fills a private reference cache; the tests then check the outputs against the
schema and against each other (CSV vs JSON, EXR maps vs pooled statistics, a rebuilt page vs
the original), a warm run reusing the cache, and interrupted runs leaving the report intact.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _report_cdp import Browser

pytestmark = pytest.mark.reference

SCENE_A = """
name = "e2e_spec_sphere"
description = "A shiny sphere under a point light (e2e test)."
colors = "linear"
[image]
width = 40
height = 30
[camera]
eye = [0, 0, 4]
fov_y_deg = 40
[light_model]
ambient = [0.1, 0.1, 0.1]
[[lights]]
kind = "point"
position = [2, 2, 3]
attenuation = [0, 0, 0.06]
[[materials]]
name = "plastic"
diffuse = [0.7, 0.25, 0.2]
ambient = [0.7, 0.25, 0.2]
specular = [0.5, 0.5, 0.5]
shininess = 30
[[objects]]
shape = "sphere"
name = "ball"
material = "plastic"
radius = 1
tessellation = 16
[sweep]
shading = ["gouraud", "phong"]      # gouraud-linear: the default variant the summary ranks by
tessellation = [8, 16]
workflow = ["linear", "legacy"]
reference_spp = [8]
[reference]
spp = 32
"""

SCENE_B = """
name = "e2e_box"
description = "A box <script>window.__pwned = 1</script> & a plane (e2e test)."
colors = "srgb"
[image]
width = 36
height = 24
[camera]
eye = [2, 2, 4]
fov_y_deg = 45
[[lights]]
kind = "directional"
direction = [-0.3, -1, -0.5]
[[materials]]
name = "grey"
diffuse = [0.6, 0.6, 0.6]
[[objects]]
shape = "box"
material = "grey"
size = [1, 1, 1]
tessellation = 2
[[objects]]
shape = "plane"
material = "grey"
center = [0, -0.5, 0]
size = [4, 4]
tessellation = 2
[sweep]
shading = ["gouraud"]
workflow = ["linear", "legacy"]
reference_spp = [8]
[reference]
spp = 32
"""


def _env(cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["COMPARE_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    return env


def _cmd(scenes: list[Path], out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "compare", "run", *map(str, scenes), "--out", str(out), "--quick",
            "--no-progress", *extra]


@pytest.fixture(scope="module")
def e2e(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    scenes = []
    for text in (SCENE_A, SCENE_B):
        name = text.split('"')[1]
        p = root / f"{name}.toml"
        p.write_text(text)
        scenes.append(p)
    cache, out = root / "cache", root / "reports" / "latest"
    from compare.experiment.variant_cache import code_fingerprint
    code = code_fingerprint()
    t0 = time.perf_counter()
    r = subprocess.run(_cmd(scenes, out), env=_env(cache), capture_output=True, text=True, timeout=600,
                       check=False)
    cold_s = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr[-3000:]
    return {"root": root, "scenes": scenes, "cache": cache, "out": out, "cold_s": cold_s, "code": code,
            "summary": json.loads((out / "summary.json").read_text())}


def test_summary_matches_schema_and_plan(e2e):
    import jsonschema

    from compare.experiment.plan import ExperimentSettings, plan_variants, quick_scene
    from compare.experiment.summary_file import SCHEMA_VERSION, load_schema
    from compare.scene.features import sweep_axes
    from compare.scene.load import load_scene

    s = e2e["summary"]
    jsonschema.Draft202012Validator(load_schema()).validate(s)
    assert s["schema_version"] == SCHEMA_VERSION and s["settings"]["quick"] is True
    assert s["provenance"]["packages"]["mitsuba"] == "3.9.1"
    assert [x["name"] for x in s["scenes"]] == ["e2e_spec_sphere", "e2e_box"]
    for path, rec in zip(e2e["scenes"], s["scenes"]):
        scene = quick_scene(load_scene(path), ExperimentSettings(quick=True))
        planned = {v.id for v in plan_variants(scene, sweep_axes(scene), include_gl=True)}
        got = {v["id"] for v in rec["variants"] if v["renderer"] != "reference"}
        gl_left = {k.split(".", 1)[1] for k in rec["left_out"] if k.startswith("variant.gl-")}
        assert got | gl_left == planned            # every planned variant ran or is explained
        for v in rec["variants"]:
            if v["renderer"] != "reference":
                assert len(v["samples_s"]) == 5    # warm-up + 5 repeats (docs/design.md §7)
                assert v["wall_s"] == pytest.approx(float(np.median(v["samples_s"])), rel=1e-12)
    sphere, box = s["scenes"]
    # scene B has no specular term, so the specular axis (unset) and the feature are left out
    assert "specular" in box["left_out"] and box["features"]["has_specular"] is False
    assert len([v for v in sphere["variants"] if v["renderer"] == "heuristic"]) == 2 * 2 * 2


def test_csv_rows_match_json(e2e):
    rows = list(csv.DictReader((e2e["out"] / "summary.csv").open()))
    pairs = [(sc, v) for sc in e2e["summary"]["scenes"] for v in sc["variants"]]
    assert len(rows) == len(pairs)
    for row, (sc, v) in zip(rows, pairs):
        assert (row["scene"], row["variant"], row["renderer"]) == (sc["name"], v["id"], v["renderer"])
        assert float(row["all_mean"]) == pytest.approx(v["stats"]["all"]["mean"], rel=1e-12)
        assert float(row["wall_s"]) == pytest.approx(v["wall_s"], rel=1e-12)


def test_exr_maps_rebuild_the_statistics(e2e):
    from compare.core.imageio import read_exr

    out = e2e["out"]
    n = 0
    for sc in e2e["summary"]["scenes"]:
        ch, meta = read_exr(out / sc["reference"]["files"]["image"])
        assert meta["compare:scene"] == sc["name"] and ch["R"].dtype == np.float32
        for v in sc["variants"]:
            img, meta = read_exr(out / v["files"]["image"])
            assert set(img) >= {"R", "G", "B"} and img["G"].shape == (sc["image"]["height"],
                                                                      sc["image"]["width"])
            maps, _ = read_exr(out / v["files"]["delta_e"])
            de = maps["delta_e"].astype(np.float64)
            de = de[np.isfinite(de)]
            # the EXR stores the float32 map losslessly, so its mean is the pooled mean up to
            # float64 summation order (~1e-15 relative)
            assert de.mean() == pytest.approx(v["stats"]["all"]["mean"], rel=1e-9)
            n += 1
    assert n >= 10


def test_rebuild_gives_the_same_page(e2e, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(e2e["out"], copy)
    (copy / "index.html").unlink()
    r = subprocess.run([sys.executable, "-m", "compare", "report", "--rebuild", "--out", str(copy)],
                       env=_env(e2e["cache"]), capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    # the page is a function of summary.json and the EXR files alone
    assert (copy / "index.html").read_bytes() == (e2e["out"] / "index.html").read_bytes()


def test_escaping_in_the_page(e2e):
    page = (e2e["out"] / "index.html").read_text()
    assert "<script>window.__pwned" not in page
    assert "&lt;script&gt;window.__pwned = 1&lt;/script&gt; &amp; a plane" in page


def test_warm_run_reuses_cached_references(e2e, tmp_path):
    out = tmp_path / "warm"
    # leftovers of writes killed an hour ago, in both caches: a warm run writes nothing, yet
    # must remove them (a young one may be another process writing, and stays)
    from compare.core.diskcache import STALE_TMP_S
    past = time.time() - STALE_TMP_S - 60
    stale = [e2e["cache"] / ".tmp-0123-99-dead", e2e["cache"] / "variants" / ".tmp-4567-99-dead"]
    young = e2e["cache"] / ".tmp-89ab-98-busy"
    for d in (*stale, young):
        d.mkdir(parents=True)
        (d / "image.exr").write_bytes(b"half")
    for d in stale:
        os.utime(d / "image.exr", (past, past))
        os.utime(d, (past, past))
    t0 = time.perf_counter()
    r = subprocess.run(_cmd(e2e["scenes"], out), env=_env(e2e["cache"]), capture_output=True,
                       text=True, timeout=600, check=False)
    warm_s = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr[-3000:]
    assert not any(d.exists() for d in stale) and young.exists()
    warm = json.loads((out / "summary.json").read_text())
    from compare.core.imageio import read_exr
    from compare.experiment.variant_cache import code_fingerprint
    # the variant cache key includes the package's source: if compare/ changed between the two
    # runs (someone editing the checkout), the cache must NOT hand back the old measurements
    code_unchanged = code_fingerprint() == e2e["code"]
    for c, w in zip(e2e["summary"]["scenes"], warm["scenes"]):
        assert w["reference"]["cached"] is True
        # a cache hit hands back the stored render: same pass times, same pixels
        assert w["reference"]["pass_times_s"] == c["reference"]["pass_times_s"]
        a = read_exr(e2e["out"] / c["reference"]["files"]["image"])[0]["G"]
        b = read_exr(out / w["reference"]["files"]["image"])[0]["G"]
        assert np.array_equal(a, b)
        # variant records come from the variant cache: the cold run's measurement, marked
        for cv, wv in zip(c["variants"], w["variants"]):
            assert wv["id"] == cv["id"]
            if wv["renderer"] != "reference" and code_unchanged:
                assert wv["cached"] is True and cv["cached"] is False
                assert wv["wall_s"] == cv["wall_s"] and wv["stats"] == cv["stats"]
                assert wv["measured_utc"] == cv["measured_utc"]
            elif wv["renderer"] != "reference":
                assert wv["cached"] is False
    print(f"cold {e2e['cold_s']:.1f} s, warm {warm_s:.1f} s")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_interrupt_leaves_previous_report(e2e, tmp_path, sig):
    out = tmp_path / "reports" / "latest"
    shutil.copytree(e2e["out"], out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    proc = subprocess.Popen(_cmd(e2e["scenes"], out, "--no-cache"), env=_env(e2e["cache"]),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    staged = None
    while time.monotonic() < deadline and proc.poll() is None:
        st = [p for p in out.parent.glob(".staging-latest-*") if (p / "e2e_spec_sphere").exists()]
        if st:
            staged = st[0]
            break
        time.sleep(0.02)
    assert staged is not None, "the run finished or failed before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before                          # previous report byte for byte
    assert not staged.exists()                      # the partial run was removed
    assert sorted(p.name for p in out.parent.iterdir()) == [".lock-latest", "latest"]   # and the lock file


@pytest.fixture
def browser(tmp_path):
    # the browser marker of the test has checked that chromium is installed (tests/conftest.py)
    b = Browser(tmp_path / "profile")
    yield b
    b.close()


@pytest.mark.browser
def test_page_loads_cleanly_in_chromium(e2e, browser, tmp_path):
    """No console errors, every <img> decodes, the screenshot is not blank, no script ran."""
    page = e2e["out"] / "index.html"
    browser.open(page.resolve().as_uri())
    # scenes open on a click and images beside the page load lazily: open and load them all
    browser.evaluate("document.querySelectorAll('details').forEach(d => d.open = true); "
                     "document.querySelectorAll('img').forEach(i => i.loading = 'eager'); 0")
    widths = browser.evaluate(
        "Promise.all(Array.from(document.images).map("
        "i => i.decode().then(() => i.naturalWidth, () => 0)))")
    n_tags = page.read_text().count("<img ")
    assert len(widths) == n_tags and n_tags > 10
    assert all(w > 0 for w in widths), f"{sum(w == 0 for w in widths)} image(s) failed to decode"
    # the description's <script> is text: it did not run, and the reader sees it verbatim
    assert browser.evaluate("typeof window.__pwned") == "undefined"
    assert "<script>window.__pwned = 1</script>" in browser.evaluate("document.body.innerText")
    # the table of contents links to every scene section
    ids = browser.evaluate("Array.from(document.querySelectorAll('nav.toc a')).map(a => "
                           "!!document.getElementById(a.getAttribute('href').slice(1)))")
    assert ids and all(ids)
    png = browser.screenshot()
    (tmp_path / "screenshot.png").write_bytes(png)
    import matplotlib.image as mpimg
    shot = mpimg.imread(io.BytesIO(png), format="png")
    assert shot.shape[:2] == (browser.height, browser.width)
    # not blank: a page of text, tables and images has many distinct grey levels
    assert float(np.var(shot[..., :3])) > 1e-3
    assert len(np.unique((shot[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    errors = browser.console_errors()
    assert errors == [], errors


@pytest.mark.browser
def test_page_in_chromium_ranks_fits_flips_and_reads(e2e, parts):
    """The summary is ranked and fits 1280 px; the default page is short; the first scene's
    viewer flips on click and reads the pixel under the cursor."""
    from _playwright import chromium_page

    url = (e2e["out"] / "index.html").resolve().as_uri()
    scenes = e2e["summary"]["scenes"]

    def default_mean(s):                  # the default variant: Gouraud shading, linear workflow
        return next(v["stats"]["all"]["mean"] for v in s["variants"]
                    if v["renderer"] == "heuristic" and v["id"].startswith("gouraud-linear-"))
    expected = sorted(scenes, key=lambda s: -default_mean(s))
    with chromium_page(parts, width=1280) as (page, errors):
        page.goto(url)
        names = page.locator("table.summary tbody tr td:nth-child(2)").all_inner_texts()
        assert names == [s["name"] for s in expected]
        means = [float(t.split()[0]) for t in page.locator("table.summary tbody tr td:nth-child(3)").all_inner_texts()]
        assert means == sorted(means, reverse=True)
        # the summary fits: no horizontal scroll at 1280 px
        widths = page.evaluate("(() => { const t = document.querySelector('table.summary'); "
                               "return [t.scrollWidth, t.closest('.scroll').clientWidth]; })()")
        assert widths[0] <= widths[1], widths
        assert page.locator("#findings").inner_text().startswith("The default variant")
        page.set_viewport_size({"width": 1400, "height": 900})
        assert page.evaluate("document.documentElement.scrollHeight") <= 40000
        # the first scene: closed by default, opened by a click on its heading
        first = page.locator("details.scene").first
        assert first.get_attribute("open") is None
        first.locator("> summary").click()
        page.wait_for_selector("details.scene[open] .viewer[data-ready='1']", timeout=20000)
        root = first.locator(".viewer")
        canvas = first.locator("canvas.vw-img")
        canvas.hover()                          # scrolls it into view, the pointer at its centre
        readout = first.locator(".vw-readout")
        assert "ΔE00" in readout.inner_text() and "linear RGB" in readout.inner_text()
        assert float(readout.get_attribute("data-de")) >= 0.0
        shown = root.get_attribute("data-showing")
        canvas.click()
        assert root.get_attribute("data-showing") != shown
        # the table of contents opens the collapsed scene it links to
        last = page.locator("details.scene").last
        assert last.get_attribute("open") is None
        page.locator("nav.toc a").nth(len(scenes)).click()
        assert last.get_attribute("open") is not None
        assert errors == [], errors

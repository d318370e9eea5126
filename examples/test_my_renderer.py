"""Example: assert that your renderer's image of an OBJ scene is close to the comparator's reference.

Run it from the repository root (``-p`` loads the plugin; in your own project put
``pytest_plugins = ["compare.testing"]`` in the top-level ``conftest.py`` instead)::

    .venv/bin/python -m pytest -p compare.testing examples/test_my_renderer.py

"Your renderer" here is the comparator's own heuristic (OpenGL fixed-function) renderer drawing
the McGuire Cornell box straight from its ``.obj``/``.mtl``; replace ``render_mine`` by whatever
writes your PNG or EXR. The fixture renders the scene's reference at the image's size (cached
on disk after the first run) and fails the test when the noise-corrected ΔE00 mean or p95 is
above the bound, naming each statistic with its 95 % interval and the reference's noise floor.
The same comparison from the command line, with its page and maps::

    .venv/bin/python -m compare diff tests/data/cornell/CornellBox-Original.obj out/mine.png --out out/diff
"""

from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "tests" / "data" / "cornell" / "CornellBox-Original.obj"


def render_mine(path: Path) -> Path:
    import compare
    from compare.report.figures import image_png
    scene = compare.load_scene(SCENE)
    scene = replace(scene, image=replace(scene.image, width=80, height=60))
    path.write_bytes(image_png(compare.render_heuristic(scene, shading="phong").xyz))
    return path


def test_my_renderer_is_close_to_the_reference(compare_reference, tmp_path):
    image = render_mine(tmp_path / "mine.png")
    # bounds for the OpenGL model against full light transport; tighten them for a path tracer
    summary = compare_reference(SCENE, image, mean=25.0, p95=60.0, spp=64)
    assert summary["mean"] is not None

"""The run's peak-memory estimate against the peak a run really reaches, and the budget's refusal."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from _scenes import small_sweep_scene

from compare.cli import EXIT_BAD_INPUT, main
from compare.experiment.memory import MemoryEstimate, check_memory_budget, estimate_peak

REPO = Path(__file__).resolve().parent.parent


def _scene(tmp_path: Path, width: int, tessellation: int, name: str = "m") -> Path:
    txt = (small_sweep_scene(name).replace("width = 24", f"width = {width}")
           .replace("height = 18", f"height = {width}").replace("tessellation = 12", f"tessellation = {tessellation}"))
    p = tmp_path / f"{name}.toml"
    p.write_text(txt)
    return p


MEASURE = textwrap.dedent("""
    import json, resource, sys
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import _memory_estimate, run_scenes
    from compare.scene.load import load_scene
    path, width, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    exp = ExperimentSettings(quick=True, quick_width=width, quick_spp=8, warmup=0, repeats=1)
    estimate = _memory_estimate(load_scene(path), exp)
    run_scenes([path], out_dir=out, cache=False, settings=exp)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024      # Linux: kB
    print(json.dumps({"estimate": estimate.peak_bytes, "peak": peak}))
""")


def test_the_estimate_bounds_the_measured_peak(tmp_path):
    # 160 x 160 px and a sphere of 2 x 384 x 191 = 147 k triangles: pixels and triangles both
    # weigh (0.16 and 0.07 GB of the model), in a run of about ten seconds
    path = _scene(tmp_path, 160, 384)
    r = subprocess.run([sys.executable, "-c", MEASURE, str(path), "160", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=REPO, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.splitlines()[-1])
    # an upper bound (its coefficients are rounded up from measured peaks) that is not loose: it
    # lay 16-50 % above the peaks of the runs it was fitted to (cached and uncached kernels);
    # 1.6x leaves room for another machine's libraries
    assert got["peak"] <= got["estimate"] <= 1.6 * got["peak"], got


def test_a_run_above_the_budget_is_refused_before_rendering(tmp_path, capsys):
    path = _scene(tmp_path, 4096, 12, name="big")
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--no-progress", "--memory-budget", "8"])
    assert rc == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "estimated peak memory" in err and "exceeds the memory budget 8.00 GiB" in err
    assert "16777216 px" in err and not out.exists()


def test_the_budget_compares_the_largest_scene():
    small = MemoryEstimate("a", estimate_peak(10_000, 100, 2), 10_000, 100, 2)
    big = MemoryEstimate("b", estimate_peak(4_000_000, 100, 2), 4_000_000, 100, 2)
    check_memory_budget([small, big], big.peak_bytes)          # at the budget: allowed
    with pytest.raises(Exception, match="scene 'b'"):
        check_memory_budget([small, big], big.peak_bytes - 1)


def test_a_tessellation_override_obeys_the_triangle_bound(tmp_path, capsys):
    # a box at 2048: 12 x 2048^2 = 50.3 M triangles, three times the schema's 2**24 (a scene file
    # asking for it is refused on loading; the override was not)
    path = _scene(tmp_path, 24, 12)
    path.write_text(path.read_text().replace('shape = "sphere"', 'shape = "box"'))
    rc = main(["render", str(path), "--tessellation", "2048", "--out", str(tmp_path / "r")])
    assert rc == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--tessellation 2048" in err and f"{12 * 2048 ** 2} triangles" in err and not (tmp_path / "r").exists()

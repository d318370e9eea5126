"""Property tests: random invalid or mutated scene files give a SceneError naming the key, never a traceback."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.core.errors import SceneError
from compare.scene.load import loads_scene
from compare.scene.model import Scene

SCENES = Path(__file__).resolve().parents[1] / "scenes"
# Small, fast scenes that together hold every section (fog, spot, mesh, colour material, sweep, reference).
NAMES = ("diffuse_sphere", "spot_light", "fog_exp", "ply_mesh", "colour_material", "point_attenuation",
         "cornell_box", "wright_guild_primaries")
BASES = {n: tomllib.loads((SCENES / f"{n}.toml").read_text()) for n in NAMES}
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _leaves(d, prefix=""):
    """(key path, value) of every leaf; list indices of tables as [i]; numeric lists kept whole too."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(d, list) and d and all(isinstance(x, dict) for x in d):
        for i, v in enumerate(d):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, d
        if isinstance(d, list):
            for i, v in enumerate(d):
                yield f"{prefix}[{i}]", v


def _split(path: str) -> list:
    out: list = []
    for part in path.split("."):
        name, *idx = part.replace("]", "").split("[")
        out.append(name)
        out.extend(int(i) for i in idx)
    return out


def _set(d, path: str, value):
    keys = _split(path)
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value


def _load(data: dict) -> Scene:
    return loads_scene(tomli_w.dumps(data), SCENES / "x.toml")


junk = st.one_of(
    st.none().map(lambda _: "text"), st.text(max_size=8), st.booleans(),
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.sampled_from(["a", "radius", "x"]), st.integers(), max_size=2),
)


@SETTINGS
@given(name=st.sampled_from(NAMES), data=st.data(), value=junk)
def test_any_mutation_loads_or_raises_scene_error(name, data, value):
    base = copy.deepcopy(BASES[name])
    path = data.draw(st.sampled_from([p for p, _ in _leaves(base)]))
    _set(base, path, value)
    try:
        scene = _load(base)
    except SceneError as exc:
        msg = str(exc)
        assert msg.startswith(str(SCENES / "x.toml")) and "\n" not in msg
        assert exc.key            # the TOML is valid (tomli_w wrote it), so a field is to blame
    else:
        assert isinstance(scene, Scene)


# Fields with a fixed range in every scene that has them: a value outside it must be reported at that key.
RANGED = {
    "camera.fov_y_deg": st.one_of(st.floats(max_value=0.0), st.floats(min_value=180.0)),
    "image.width": st.one_of(st.integers(max_value=0), st.integers(min_value=8193)),
    "image.height": st.one_of(st.integers(max_value=0), st.integers(min_value=8193)),
    "materials[0].shininess": st.one_of(st.floats(max_value=-1e-9), st.floats(min_value=1.0000001e6)),
    "light_model.local_viewer": st.one_of(st.integers(), st.text(max_size=3)),
    "lights[0].spot_cutoff_deg": st.one_of(st.floats(90.0001, 179.999), st.floats(180.0001, 1e9),
                                           st.floats(max_value=-1e-9)),
    "lights[0].spot_exponent": st.floats(max_value=-1e-9),
    "fog.density": st.floats(max_value=-1e-9),
    "objects[0].tessellation": st.one_of(st.integers(max_value=0), st.integers(min_value=4097),
                                         st.floats(0.5, 100.5).filter(lambda x: x != int(x))),
}
NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])


@SETTINGS
@given(name=st.sampled_from(NAMES), data=st.data())
def test_out_of_range_value_is_reported_at_its_key(name, data):
    base = copy.deepcopy(BASES[name])
    present = {p for p, _ in _leaves(base)}
    keys = sorted(k for k in RANGED if k in present)
    if not keys:
        return
    key = data.draw(st.sampled_from(keys))
    value = data.draw(RANGED[key])
    _set(base, key, value)
    with pytest.raises(SceneError) as info:
        _load(base)
    assert info.value.key == key, (key, value, str(info.value))
    assert "expected" in str(info.value)


@SETTINGS
@given(name=st.sampled_from(NAMES), data=st.data(), bad=NONFINITE)
def test_non_finite_number_is_reported_at_its_key(name, data, bad):
    base = copy.deepcopy(BASES[name])
    numeric = [p for p, v in _leaves(base) if isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool))]
    key = data.draw(st.sampled_from(numeric))
    _set(base, key, bad)
    with pytest.raises(SceneError) as info:
        _load(base)
    assert info.value.key == key, (key, str(info.value))


@SETTINGS
@given(name=st.sampled_from(NAMES), data=st.data(), extra=st.from_regex(r"[a-z]{1,6}_zz", fullmatch=True))
def test_unknown_key_is_reported_with_its_path(name, data, extra):
    base = copy.deepcopy(BASES[name])
    tables = [""]
    tables += [k for k, v in base.items() if isinstance(v, dict)]
    tables += [f"{k}[{i}]" for k, v in base.items() if isinstance(v, list) and v and isinstance(v[0], dict)
               for i in range(len(v))]
    where = data.draw(st.sampled_from(tables))
    if where:
        _set(base, f"{where}.{extra}", 1)
    else:
        base[extra] = 1
    with pytest.raises(SceneError) as info:
        _load(base)
    assert info.value.key == (f"{where}.{extra}" if where else extra)
    assert "unknown key" in str(info.value)


@SETTINGS
@given(text=st.text(max_size=200))
def test_arbitrary_text_never_raises_anything_else(text):
    try:
        loads_scene(text, "fuzz.toml")
    except SceneError as exc:
        assert str(exc).startswith("fuzz.toml")

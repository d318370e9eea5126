"""The scene model: frozen dataclasses that describe one scene in OpenGL terms.

This is the in-memory form of a scene file. :func:`compare.scene.load.load_scene` builds it from
TOML and validates every field; code that builds a :class:`Scene` by hand is trusted to respect
the ranges documented in ``docs/scene-reference.md``. Every default is read from the scene
schema (:mod:`compare.scene.schema`), the one place a key's type, default and range are written.

Conventions
-----------
-   All colours stored here are **linear** (scene-referred) RGB triples in the sRGB/BT.709
    primaries with a D65 white, whatever ``colors`` the file used: a file with
    ``colors = "srgb"`` is decoded once at load time. ``Scene.colors`` remembers the file's
    encoding. The heuristic ``legacy`` workflow re-encodes colours with the sRGB curve before it
    runs the lighting equation (see :func:`compare.core.colour.srgb_encode`).
-   Positions and directions are world-space triples; the camera's ``look_at`` defines eye
    space, and lights are specified in world space (as if ``glLight`` were called with the view
    matrix on the modelview stack).
-   Angles are in degrees where the name says ``_deg``.
"""

# ruff: noqa: RUF009 - every default is read once from the schema; all are immutable (tuples, numbers, str)
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from compare.scene import schema as S
from compare.scene.schema import (  # noqa: F401 - re-exported: the model's vocabulary
    SHADING_MODES,
    SHAPE_KINDS,
    SPECULAR_MODELS,
    TESSELLATION_RANGE,
    WORKFLOWS,
)

Vec3 = tuple[float, float, float]

LightKind = Literal["directional", "point", "spot"]
ShapeKind = Literal["sphere", "plane", "box", "cylinder", "torus", "mesh"]
FogMode = Literal["none", "linear", "exp", "exp2"]
FogDistance = Literal["eye_z", "radial"]
SpecularModel = Literal["blinn", "phong"]
NormalsMode = Literal["file", "average", "angle"]



@dataclass(frozen=True)
class SpectrumSpec:
    """A spectrum named in a scene file, for the reference renderer.

    Exactly one of the three forms is used, chosen by ``kind``:

    -   ``"named"``: ``name`` is a key of colour-science's bundled datasets (illuminants such as
        ``"D65"``, ``"A"``, ``"FL2"``, ``"LED-B1"``; ColorChecker patches such as
        ``"ColorChecker N Ohta:dark skin"``), resolved by :mod:`compare.scene.spectra`.
    -   ``"monochromatic"``: a line at ``wavelength_nm`` (360..830).
    -   ``"sampled"``: ``wavelengths_nm`` (strictly increasing, 360..830) and ``values`` (>= 0).
    """

    kind: Literal["named", "monochromatic", "sampled"]
    name: str | None = None
    wavelength_nm: float | None = None
    wavelengths_nm: tuple[float, ...] = ()
    values: tuple[float, ...] = ()


@dataclass(frozen=True)
class ImageSpec:
    """Output image size in pixels."""

    width: int = S.default("image", "width")
    height: int = S.default("image", "height")


@dataclass(frozen=True)
class Camera:
    """A ``gluLookAt`` + ``gluPerspective`` camera (vertical field of view, square pixels)."""

    eye: Vec3 = S.default("camera", "eye")
    target: Vec3 = S.default("camera", "target")
    up: Vec3 = S.default("camera", "up")
    fov_y_deg: float = S.default("camera", "fov_y_deg")
    near: float = S.default("camera", "near")
    far: float = S.default("camera", "far")


@dataclass(frozen=True)
class LightModel:
    """``glLightModel`` state plus the specular model (an option beyond OpenGL)."""

    ambient: Vec3 = S.default("light_model", "ambient")                      # GL_LIGHT_MODEL_AMBIENT
    local_viewer: bool = S.default("light_model", "local_viewer")            # GL_LIGHT_MODEL_LOCAL_VIEWER
    two_sided: bool = S.default("light_model", "two_sided")                  # GL_LIGHT_MODEL_TWO_SIDE
    specular: SpecularModel = S.default("light_model", "specular")           # "blinn" (n·h) or "phong" (r·v)
    separate_specular: bool = S.default("light_model", "separate_specular")  # GL_SEPARATE_SPECULAR_COLOR


@dataclass(frozen=True)
class Light:
    """One OpenGL light, defaults of ``GL_LIGHT0`` (the GL 2.1 specification, tables 6.9-6.11).

    ``direction`` is the direction the light *travels* (directional lights); OpenGL's
    ``GL_POSITION`` for such a light is ``(-direction, 0)``. ``attenuation`` = (k0, k1, k2)
    applies to point and spot lights only. ``spot_cutoff_deg`` is in [0, 90] or exactly 180
    (no spot); ``spot_exponent`` >= 0 (OpenGL allows up to 128; larger values are an option).
    ``spectrum`` (optional) is the reference's emission spectrum; when it is given,
    ``diffuse`` and ``specular`` hold its linear sRGB (luminance ``luminance``) for the
    heuristic side. ``stands_for`` names an emissive object this light approximates on the
    heuristic side only (OpenGL emission lights nothing else); the reference skips the light and
    renders the object's area emitter instead.
    """

    kind: LightKind = S.default("lights", "kind")
    position: Vec3 = S.default("lights", "position")
    direction: Vec3 = S.default("lights", "direction")
    ambient: Vec3 = S.default("lights", "ambient")
    diffuse: Vec3 = S.default("lights", "diffuse")
    specular: Vec3 = S.default("lights", "specular")
    attenuation: Vec3 = S.default("lights", "attenuation")
    spot_direction: Vec3 = S.default("lights", "spot_direction")
    spot_exponent: float = S.default("lights", "spot_exponent")
    spot_cutoff_deg: float = S.default("lights", "spot_cutoff_deg")
    spectrum: SpectrumSpec | None = None
    luminance: float = S.default("lights", "luminance")
    stands_for: str = S.default("lights", "stands_for")

    @property
    def is_positional(self) -> bool:
        return self.kind in ("point", "spot")

    @property
    def is_spot(self) -> bool:
        return self.kind == "spot" and self.spot_cutoff_deg != 180.0

    @property
    def is_attenuated(self) -> bool:
        return self.is_positional and tuple(self.attenuation) != (1.0, 0.0, 0.0)


@dataclass(frozen=True)
class Material:
    """An OpenGL material, defaults of OpenGL's default material (the GL 2.1 specification, tables 6.9-6.11).

    The same material applies to front and back faces (``GL_FRONT_AND_BACK``).
    ``shininess`` >= 0 (OpenGL allows up to 128; larger values are an option).
    ``reflectance_spectrum`` (optional) is the reference's reflectance; when it is given,
    ``ambient`` and ``diffuse`` hold its linear sRGB under D65 for the heuristic side.
    """

    name: str = "default"                   # the material objects without one use
    ambient: Vec3 = S.default("materials", "ambient")
    diffuse: Vec3 = S.default("materials", "diffuse")
    specular: Vec3 = S.default("materials", "specular")
    emission: Vec3 = S.default("materials", "emission")
    shininess: float = S.default("materials", "shininess")
    reflectance_spectrum: SpectrumSpec | None = None
    metal: bool = S.default("materials", "metal")

    @property
    def has_specular(self) -> bool:
        return max(self.specular) > 0.0

    @property
    def has_emission(self) -> bool:
        return max(self.emission) > 0.0


@dataclass(frozen=True)
class SceneObject:
    """One shape with its placement and material.

    The object-to-world transform is ``T(center) · R(rotation_deg) · S(scale)`` with the
    rotation applied as X, then Y, then Z (degrees), i.e. ``R = Rz · Ry · Rx``.

    Shape parameters (the loader rejects those a shape does not take):

    -   sphere: ``radius``; ``tessellation`` = segments around (latitude rings = tessellation / 2).
    -   plane: a square of side ``size[0]`` x ``size[2]`` in the local XZ plane, normal +Y;
        ``tessellation`` = subdivisions per side.
    -   box: ``size`` (full extents); ``tessellation`` = subdivisions per face edge.
    -   cylinder: ``radius``, ``height`` along local Y, closed with caps; ``tessellation`` =
        segments around.
    -   torus: ``major_radius``, ``minor_radius`` in the local XZ plane; ``tessellation`` =
        segments around the major circle (the minor circle gets tessellation / 2).
    -   mesh: ``file`` (PLY or OBJ, resolved relative to the scene file); ``normals`` =
        ``"file"`` (use the file's vertex normals; falls back to ``normals_fallback``),
        ``"average"`` or ``"angle"`` (recompute by plain or angle-weighted averaging).

    ``group`` and ``usemtl`` (OBJ files only) select the faces written under that ``g``/``o``
    name and with that ``usemtl`` material; unset, every face of the file is drawn.

    ``color`` (optional) is the colour-material trick: it sets this object's ambient and diffuse
    (Ka = Kd = color), leaving specular, emission and shininess from ``material``.
    """

    shape: ShapeKind
    material: str = S.default("objects", "material")
    center: Vec3 = S.default("objects", "center")
    rotation_deg: Vec3 = S.default("objects", "rotation_deg")
    scale: Vec3 = S.default("objects", "scale")
    radius: float = S.default("shapes", "radius")
    size: Vec3 = S.default("shapes", "size", "box")
    height: float = S.default("shapes", "height")
    major_radius: float = S.default("shapes", "major_radius")
    minor_radius: float = S.default("shapes", "minor_radius")
    tessellation: int = S.default("shapes", "tessellation", "sphere")
    file: Path | None = None
    normals: NormalsMode = S.default("shapes", "normals")
    normals_fallback: Literal["average", "angle"] = S.default("shapes", "normals_fallback")
    color: Vec3 | None = None
    name: str = ""
    group: str | None = None
    usemtl: str | None = None


@dataclass(frozen=True)
class Fog:
    """``glFog`` state; ``mode = "none"`` disables fog.

    ``distance`` is OpenGL's default ``"eye_z"`` (|z_eye|, interpolated) or ``"radial"``
    (Euclidean eye distance, evaluated per fragment). ``albedo`` is the single-scattering albedo
    of the reference's scattering medium (0 = absorbing only; None = the fog colour) and
    ``phase_g`` its Henyey–Greenstein asymmetry (0 = isotropic); the heuristic ignores both.
    """

    mode: FogMode = S.default("fog", "mode")
    color: Vec3 = S.default("fog", "color")
    density: float = S.default("fog", "density")
    start: float = S.default("fog", "start")
    end: float = S.default("fog", "end")
    distance: FogDistance = S.default("fog", "distance")
    albedo: float | None = S.default("fog", "albedo")
    phase_g: float = S.default("fog", "phase_g")

    @property
    def enabled(self) -> bool:
        return self.mode != "none"


@dataclass(frozen=True)
class Sweep:
    """Heuristic variants the report runs (each axis a tuple of values)."""

    shading: tuple[str, ...] = S.default("sweep", "shading")
    tessellation: tuple[int, ...] = S.default("sweep", "tessellation")    # empty: each object's own
    specular: tuple[str, ...] = S.default("sweep", "specular")            # empty: the light model's
    workflow: tuple[str, ...] = S.default("sweep", "workflow")
    reference_spp: tuple[int, ...] = S.default("sweep", "reference_spp")


@dataclass(frozen=True)
class ReferenceSettings:
    """Optional overrides for the reference renderer; unset fields are derived from the scene."""

    spp: int | None = S.default("reference", "spp")                  # total over both halves
    max_time_s: float | None = S.default("reference", "max_time_s")
    noise_target_p95: float = S.default("reference", "noise_target_p95")
    integrator: Literal["auto", "direct", "path", "volpath"] = S.default("reference", "integrator")
    max_depth: int | None = S.default("reference", "max_depth")
    seed: int = S.default("reference", "seed")
    point_reference_distance: float | None = S.default("reference", "point_reference_distance")
    ambient: Literal["auto", "environment", "interreflection"] = S.default("reference", "ambient")


@dataclass(frozen=True)
class Scene:
    """One scene: everything both renderers need."""

    name: str
    description: str = S.default("", "description")
    colors: Literal["srgb", "linear"] = S.default("", "colors")
    background: Vec3 = S.default("", "background")      # glClearColor (linear)
    image: ImageSpec = field(default_factory=ImageSpec)
    camera: Camera = field(default_factory=Camera)
    light_model: LightModel = field(default_factory=LightModel)
    lights: tuple[Light, ...] = ()
    materials: tuple[Material, ...] = (Material(),)
    objects: tuple[SceneObject, ...] = ()
    fog: Fog = field(default_factory=Fog)
    sweep: Sweep = field(default_factory=Sweep)
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)
    source: Path | None = None               # the file it was loaded from, for messages

    def material(self, name: str) -> Material:
        """Return the material called ``name`` (the loader guarantees it exists)."""
        for m in self.materials:
            if m.name == name:
                return m
        raise KeyError(name)

    def object_material(self, index: int) -> Material:
        """Return the effective material of object ``index``, colour material applied."""
        obj = self.objects[index]
        mat = self.material(obj.material)
        if obj.color is None:
            return mat
        from dataclasses import replace
        return replace(mat, ambient=obj.color, diffuse=obj.color, reflectance_spectrum=None)

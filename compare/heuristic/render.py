"""``render_heuristic``: the OpenGL 2.1 fixed-function pipeline.

Pipeline: meshes (world space) -> eye space (modelview = view; lights transformed by the view
like ``glLight`` under the view matrix) -> per-vertex lighting (flat/Gouraud) -> clip space ->
near-plane clipping -> window space -> visibility (:mod:`.raster`) -> per-pixel interpolation
(perspective-correct), or per-fragment lighting (Phong shading) -> colour sum -> fog.

The rasterizer resolves visibility first and the colour is computed once per covered pixel
from the winning triangle ("visibility buffer"); this is the same value OpenGL writes, since
with GL_LESS and no blending only the nearest fragment survives. The vertex stage and clipping run
in numpy; the pixel stage runs in numpy (:func:`_shade_frame_numpy`, the reference) or on Dr.Jit
(:mod:`.fast`), both on the same kernels.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace

import numpy as np

from compare.core.colour import SRGB_TO_XYZ, srgb_decode, srgb_encode
from compare.core.errors import InputError, NumericalWarning, RenderError
from compare.core.llvm import FIX_HINT, drjit_llvm_usable
from compare.core.result import RenderResult
from compare.scene.features import has_specular_term
from compare.scene.meshes import scene_meshes
from compare.scene.model import SHADING_MODES, SPECULAR_MODELS, WORKFLOWS, Scene
from compare.scene.schema import tessellation_range

from .clip import clip_faces
from .fog import apply_fog, fog_factor, gl_fog_state
from .lighting import EyeLight, PointMaterial, light_points
from .raster import barycentrics, perspective_weights, rasterize, signed_area2, snap
from .transform import apply, look_at, normal_matrix, perspective, viewport

DTYPES = ("float32", "float64")


@dataclass(frozen=True)
class MeshSoup:
    """All meshes of a scene concatenated in draw order.

    positions, normals : (V, 3) float64 world space; vertex_object : (V,) int64 object index;
    faces : (F, 3) int32 or int64 indices into the vertices, counter-clockwise seen from outside.
    """

    positions: np.ndarray
    normals: np.ndarray
    vertex_object: np.ndarray
    faces: np.ndarray


def _index_array(faces) -> np.ndarray:
    f = np.asarray(faces).reshape(-1, 3)
    return f if f.dtype in (np.int32, np.int64) else f.astype(np.int64)


def concat_meshes(meshes) -> MeshSoup:
    """Concatenate ``compare.scene.meshes.TriangleMesh`` objects (draw order = tuple order)."""
    meshes = tuple(meshes)
    if len(meshes) == 1:                  # no copies for the common single-mesh case
        m = meshes[0]
        pos = np.asarray(m.positions, dtype=np.float64).reshape(-1, 3)
        return MeshSoup(pos, np.asarray(m.normals, dtype=np.float64).reshape(-1, 3),
                        np.full(len(pos), int(m.object_index), dtype=np.int64),
                        # an integer index array as it is (int32 from the geometry: no copy)
                        _index_array(m.faces))
    P, N, O, F = [], [], [], []
    off = 0
    for m in meshes:
        pos = np.asarray(m.positions, dtype=np.float64).reshape(-1, 3)
        P.append(pos)
        N.append(np.asarray(m.normals, dtype=np.float64).reshape(-1, 3))
        O.append(np.full(len(pos), int(m.object_index), dtype=np.int64))
        F.append(np.asarray(m.faces, dtype=np.int64).reshape(-1, 3) + off)
        off += len(pos)
    if not P:
        z = np.zeros((0, 3))
        return MeshSoup(z, z, np.zeros(0, np.int64), np.zeros((0, 3), np.int64))
    return MeshSoup(np.concatenate(P), np.concatenate(N), np.concatenate(O), np.concatenate(F))


def workflow_encoder(workflow: str):
    """The function applied to every input colour: identity ("linear") or the sRGB OETF ("legacy")."""
    if workflow == "legacy":
        return lambda c: srgb_encode(np.asarray(c, dtype=np.float64))
    return lambda c: np.asarray(c, dtype=np.float64)


def material_table(scene: Scene, encode, dtype) -> PointMaterial:
    """Per-object effective materials (colour material applied): (O, 3) colours, (O,) shininess."""
    mats = [scene.object_material(i) for i in range(len(scene.objects))] or [None]
    mats = [m for m in mats if m is not None]
    if not mats:
        z = np.zeros((0, 3), dtype=dtype)
        return PointMaterial(z, z, z, z, np.zeros(0, dtype=dtype))
    return PointMaterial(
        ambient=np.array([encode(m.ambient) for m in mats], dtype=dtype),
        diffuse=np.array([encode(m.diffuse) for m in mats], dtype=dtype),
        specular=np.array([encode(m.specular) for m in mats], dtype=dtype),
        emission=np.array([encode(m.emission) for m in mats], dtype=dtype),
        shininess=np.array([m.shininess for m in mats], dtype=dtype))


def eye_lights(scene: Scene, view: np.ndarray, encode, dtype) -> tuple[EyeLight, ...]:
    """Scene lights (world space) -> eye space, as ``glLightfv`` under the view modelview.

    Directional: GL_POSITION = (-direction, 0); positional: (position, 1). The spot direction is
    transformed by the view's upper-left 3×3 and normalised (Mesa normalises it too).
    """
    v64 = view.astype(np.float64)
    out = []
    for L in scene.lights:
        if L.kind == "directional":
            pos = np.append(-np.asarray(L.direction, dtype=np.float64), 0.0)
        else:
            pos = np.append(np.asarray(L.position, dtype=np.float64), 1.0)
        pos_e = v64 @ pos
        sd = v64[:3, :3] @ np.asarray(L.spot_direction, dtype=np.float64)
        sd = sd / np.linalg.norm(sd) if np.linalg.norm(sd) > 0 else sd
        cut = float(L.spot_cutoff_deg)
        is_spot = bool(L.is_spot)
        cosc = max(float(np.cos(np.radians(cut))), 0.0) if is_spot else -1.0
        out.append(EyeLight(
            position=pos_e.astype(dtype),
            ambient=encode(L.ambient).astype(dtype), diffuse=encode(L.diffuse).astype(dtype),
            specular=encode(L.specular).astype(dtype),
            attenuation=np.asarray(L.attenuation, dtype=dtype),
            spot_direction=sd.astype(dtype), spot_exponent=float(L.spot_exponent),
            cos_cutoff=np.float32(cosc).item() if dtype == np.float32 else cosc, is_spot=is_spot))
    return tuple(out)


def _check_args(shading, workflow, specular, dtype, tessellation, objects=()):
    if shading not in SHADING_MODES:
        raise InputError(f"shading={shading!r}: allowed {', '.join(SHADING_MODES)}")
    if workflow not in WORKFLOWS:
        raise InputError(f"workflow={workflow!r}: allowed {', '.join(WORKFLOWS)}")
    if specular is not None and specular not in SPECULAR_MODELS:
        raise InputError(f"specular={specular!r}: allowed {', '.join(SPECULAR_MODELS)} or None (scene's)")
    if dtype not in DTYPES:
        raise InputError(f"dtype={dtype!r}: allowed {', '.join(DTYPES)}")
    if tessellation is None:
        return
    # The override applies to every object: the scene schema's bound for a swept tessellation
    # (the strictest shape's lower bound: 1 for planes and boxes, 3 for curved shapes).
    lo, hi = tessellation_range([o.shape for o in objects])
    if not isinstance(tessellation, (int, np.integer)) or not lo <= tessellation <= hi:
        raise InputError(f"tessellation={tessellation!r}: allowed an integer in [{lo}, {hi}] for this "
                         "scene's shapes, or None (each object's own)")


BACKENDS = ("auto", "numpy", "drjit")


def _backend(name: str) -> str:
    if name not in BACKENDS:
        raise InputError(f"backend={name!r}: allowed {', '.join(BACKENDS)}")
    if name == "numpy":
        return name
    ok, why = drjit_llvm_usable()
    if name == "auto":
        return "drjit" if ok else "numpy"
    if not ok:
        raise RenderError(f"backend='drjit': {why}; {FIX_HINT}, or use backend='numpy'")
    return name


def render_heuristic(scene: Scene, *, shading: str = "gouraud", workflow: str = "linear",
                     specular: str | None = None, tessellation: int | None = None,
                     dtype: str = "float32", clamp: bool = True, meshes=None,
                     backend: str = "auto", geometry_cache=None, kernel_timing: bool = False,
                     xyz: bool = True) -> RenderResult:
    """Render ``scene`` as OpenGL 2.1 fixed function would (GL 2.1 spec §2.11-§3.10; docs/heuristic.md).

    Parameters
    ----------
    scene : the scene (colours linear sRGB).
    shading : "flat" (provoking = last vertex), "gouraud" (per-vertex lighting, perspective-correct
        colour interpolation) or "phong" (the same equation per fragment on the interpolated eye
        position and normal).
    workflow : "linear" (light linear colours) or "legacy" (sRGB-encode every input colour first;
        the display decodes the framebuffer).
    specular : "blinn" (n·h, OpenGL) or "phong" (r·v); None: the scene's light model.
    tessellation : overrides every object's tessellation.
    dtype : "float32" (as Mesa) or "float64" for all arithmetic.
    clamp : clamp colours per vertex (per fragment for Phong shading) to [0, 1], as
        GL_CLAMP_VERTEX_COLOR; False keeps every value.
    meshes : optional pre-built ``TriangleMesh`` tuple (default ``compare.scene.meshes.scene_meshes``).
    geometry_cache : the :class:`compare.scene.geometry_cache.GeometryCache` the meshes are built in and
        served from when ``meshes`` is None; None: the process-wide default cache. A mesh file is
        parsed and an object tessellated once, not on every call.
    kernel_timing : Dr.Jit backend: record its kernel history, giving ``extras["compile_s"]``
        (code generation + LLVM compile time of the call, ≈ 0 on a kernel-cache hit) and
        ``extras["kernels"]``. Off by default, since recording makes each launch wait for its
        kernel (about a quarter of a small frame's time).
    backend : "numpy" (reference implementation), "drjit" (the same kernels fused by Dr.Jit LLVM,
        multi-threaded) or "auto" (Dr.Jit when its LLVM backend is usable, else numpy). Both give the same coverage
        and colours to float rounding (tests/test_heuristic_backends.py).
    xyz : False leaves out the XYZ image (``xyz`` is None, ``left_out["xyz"]`` says so): a caller
        that needs only the frame a GL draw gives (framebuffer and ids) saves the pass that writes
        it (a quarter to a half of a 1024² call at partial coverage).

    Returns
    -------
    RenderResult with ``framebuffer`` (H, W, 3) float32 (row 0 at the top; the values a float
    framebuffer receives, display-encoded in the legacy workflow), ``object_id`` (H, W) int32 (-1
    background), ``xyz`` (H, W, 3) float32 with display white Y = 1, ``wall_s`` (the render alone:
    vertex stage to framebuffer and XYZ, the work a GL driver does for a draw), ``settings``, and
    ``extras["prepare_s"]``: the time spent getting the triangles (mesh files, tessellation,
    normals, transforms, concatenation; a cache look-up once they are built), not in ``wall_s``.
    Non-finite framebuffer values are counted in ``extras["non_finite"]`` and warned about
    (:class:`NumericalWarning`), never replaced. From the Dr.Jit backend the three arrays are
    views of the pixel kernel's packed (H, W, 4) buffers (a 16-byte pixel stride, not
    C-contiguous): a contiguous copy would cost as much as the kernel that wrote them.
    ``extras["dropped_faces"]``: the faces of zero float64 area left out of the meshes
    (:func:`compare.scene.geometry.zero_area_faces`).
    """
    _check_args(shading, workflow, specular, dtype, tessellation, scene.objects)
    if not isinstance(xyz, bool):
        raise InputError(f"xyz={xyz!r}: allowed True or False")
    backend = _backend(backend)
    t_prepare = time.perf_counter()
    if meshes is None:
        meshes = scene_meshes(scene, tessellation, cache=geometry_cache)
    soup = concat_meshes(meshes)
    t_start = time.perf_counter()
    fb, oid, extras = _render(scene, soup, shading=shading, workflow=workflow,
                              specular=specular or scene.light_model.specular,
                              dtype=np.dtype(dtype).type, clamp=clamp, backend=backend,
                              kernel_timing=kernel_timing, want_xyz=xyz)
    xyz_image = extras.pop("xyz", None)
    if xyz and xyz_image is None:
        xyz_image = display_xyz(fb, workflow, clamp)
    wall = time.perf_counter() - t_start
    non_finite = extras.get("non_finite")      # the Dr.Jit shading kernel counts them itself
    if non_finite is None:
        non_finite = 0 if np.isfinite(fb).all() else int((~np.isfinite(fb)).any(axis=-1).sum())
    extras["non_finite"] = non_finite
    extras["dropped_faces"] = sum(int(getattr(m, "dropped_faces", 0)) for m in meshes)
    extras["prepare_s"] = t_start - t_prepare
    if non_finite:
        warnings.warn(f"render_heuristic({scene.name}): {non_finite} pixels have non-finite values",
                      NumericalWarning, stacklevel=2)
    left_out = {} if xyz else {"xyz": "not asked for (xyz=False)"}
    if not scene.fog.enabled:
        left_out["fog"] = "scene has no fog"
    if not has_specular_term(scene):
        left_out["specular"] = "every Ks (or every light's specular) is 0"
    return RenderResult(
        framebuffer=fb, object_id=oid, xyz=xyz_image, wall_s=wall,
        settings={"shading": shading, "workflow": workflow, "specular": specular or scene.light_model.specular,
                      "tessellation": tessellation, "dtype": dtype, "clamp": clamp},
        renderer="heuristic", left_out=left_out, extras=extras)


def display_xyz(fb: np.ndarray, workflow: str, clamp: bool) -> np.ndarray:
    """CIE XYZ (display white Y = 1) of a framebuffer: linear -> XYZ; legacy -> decode first.

    Legacy, clamped: the display shows clip(fb, 0, 1) through the sRGB EOTF; unclamped: the
    sign-symmetric EOTF on every value (scene-referred extension).
    """
    fb = fb.astype(np.float32, copy=False)
    if workflow == "legacy":
        fb = srgb_decode(np.clip(fb, 0, 1) if clamp else fb).astype(np.float32)
    # written out per channel with the seam's matrix: a (N, 3) @ (3, 3) BLAS product is slow
    M = SRGB_TO_XYZ.astype(np.float32)
    xyz = np.empty_like(fb)
    for c in range(3):
        xyz[..., c] = fb[..., 0] * M[c, 0] + fb[..., 1] * M[c, 1] + fb[..., 2] * M[c, 2]
    return xyz


def assemble(clip: np.ndarray, faces: np.ndarray, width: int, height: int):
    """Primitive assembly: clip triangles and map their vertices to window space.

    Parameters
    ----------
    clip : (V, 4) clip-space vertices; faces : (F, 3) vertex indices in draw order.

    Returns
    -------
    win_v : (V', 3) window coordinates (x, y px with y up, z in [0, 1]) of the V input vertices
        followed by the corners of triangles made by clipping (V' = V + 3·C).
    w_v : (V',) their clip w.
    tri : (T, 3) int64 output triangles as indices into ``win_v``, in draw order.
    parent : (T,) input face of each output triangle.
    bary : (T, 3, 3) weights of each output corner over the parent's vertices, or None when no
        face was clipped (the identity).
    """
    vp = viewport(width, height)
    scale, offset = vp.diagonal()[:3].astype(clip.dtype), vp[:3, 3].astype(clip.dtype)
    keep, xc, xp, xb = clip_faces(clip, faces)
    win_v = np.empty((len(clip), 3), dtype=clip.dtype)
    w = np.ascontiguousarray(clip[:, 3])
    with np.errstate(divide="ignore", invalid="ignore"):   # vertices behind the eye: only in clipped faces
        for k in range(3):          # per column: the same operations as x / w * s + o, without strided reads
            win_v[:, k] = np.ascontiguousarray(clip[:, k]) / w * scale[k] + offset[k]
    w_v = clip[:, 3]
    # the common case, every face inside: the faces themselves, no copy
    tri, parent = (faces, keep) if len(keep) == len(faces) else (faces[keep], keep)
    if len(xp) == 0:
        return win_v, w_v, tri, parent, None
    V = len(clip)
    xwin = (xc[..., :3] / xc[..., 3:4] * scale + offset).reshape(-1, 3)
    win_v = np.concatenate([win_v, xwin])
    w_v = np.concatenate([w_v, xc[..., 3].reshape(-1)])
    xtri = V + np.arange(3 * len(xp), dtype=np.int64).reshape(-1, 3)
    eye3 = np.eye(3, dtype=clip.dtype)
    parent = np.concatenate([keep, xp])
    order = np.argsort(parent, kind="stable")       # draw order: GL_LESS keeps the first of equal depths
    bary = np.concatenate([np.broadcast_to(eye3, (len(keep), 3, 3)), xb])[order]
    return win_v, w_v, np.concatenate([tri, xtri])[order], parent[order], bary


def window_triangles(scene: Scene, meshes, dtype: str = "float32") -> np.ndarray:
    """(T, 3, 3) window coordinates of the scene's clipped triangles (for edge-distance tests)."""
    soup = concat_meshes(meshes)
    dt = np.dtype(dtype).type
    W, H = scene.image.width, scene.image.height
    cam = scene.camera
    view = look_at(cam.eye, cam.target, cam.up).astype(dt)
    proj = perspective(cam.fov_y_deg, W / H, cam.near, cam.far).astype(dt)
    Pe = apply(view, soup.positions.astype(dt), 3)
    clip = apply(proj, Pe, 4)
    win_v, _, tri, _, _ = assemble(clip, soup.faces, W, H)
    return win_v[tri]


@dataclass(frozen=True)
class Frame:
    """Everything the pixel stage needs, after the vertex stage and primitive assembly (numpy).

    Vertex arrays (V, ...): ``Pe``/``Ne`` eye-space positions and (unnormalised) normals,
    ``vertex_object``; ``faces`` (F, 3) input faces. After clipping (see :func:`assemble`):
    ``win_v`` (V', 3) window coordinates and ``w_v`` (V',) clip w of the output corners, ``tri``
    (T, 3) output triangles, ``parent`` (T,) input face, ``bary`` weights over the parent's vertices
    (None when no triangle was clipped: the identity). ``mats`` per-object material table;
    ``lights`` eye lights;
    ``light_kw`` the light-model keywords of :func:`.lighting.light_vec`.
    """

    W: int
    H: int
    dtype: type
    shading: str
    Pe: np.ndarray
    Ne: np.ndarray
    vertex_object: np.ndarray
    faces: np.ndarray
    win_v: np.ndarray
    w_v: np.ndarray
    tri: np.ndarray
    parent: np.ndarray
    bary: np.ndarray | None
    mats: PointMaterial
    lights: tuple
    light_kw: dict
    two_sided: bool
    separate_specular: bool
    fog: object
    fog_color: np.ndarray
    background: np.ndarray
    xyz_matrix: np.ndarray | None = None


def build_frame(scene: Scene, soup: MeshSoup, *, shading, workflow, specular, dtype, clamp) -> Frame:
    """Vertex stage (eye space, float32 like Mesa's vertex program, or float64) and primitive assembly."""
    W, H = scene.image.width, scene.image.height
    cam = scene.camera
    enc = workflow_encoder(workflow)
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y_deg, W / H, cam.near, cam.far)
    lm = scene.light_model
    Pe = apply(view.astype(dtype), soup.positions.astype(dtype), 3)
    Ne = apply(normal_matrix(view).astype(dtype), soup.normals.astype(dtype), 3)
    clip = apply(proj.astype(dtype), Pe, 4)
    win_v, w_v, tri, parent, B = assemble(clip, soup.faces, W, H)
    fog, fog_color = gl_fog_state(scene.fog, enc(scene.fog.color), dtype)
    light_kw = {"scene_ambient": enc(lm.ambient).astype(dtype), "local_viewer": lm.local_viewer,
                    "specular": specular if has_specular_term(scene) else None,
                    "separate_specular": lm.separate_specular, "clamp": clamp}
    return Frame(W=W, H=H, dtype=dtype, shading=shading, Pe=Pe, Ne=Ne, vertex_object=soup.vertex_object,
                 faces=soup.faces, win_v=win_v, w_v=w_v, tri=tri, parent=parent, bary=B,
                 mats=material_table(scene, enc, dtype), lights=eye_lights(scene, view, enc, dtype),
                 light_kw=light_kw, two_sided=lm.two_sided, separate_specular=lm.separate_specular,
                 fog=fog, fog_color=fog_color,
                 background=enc(scene.background).astype(np.float32))


def _render(scene: Scene, soup: MeshSoup, *, shading, workflow, specular, dtype, clamp, backend,
            kernel_timing=False, want_xyz=True):
    W, H = scene.image.width, scene.image.height
    extras: dict = {"n_triangles": len(soup.faces), "backend": backend}
    if len(soup.faces) == 0:
        fb = np.empty((H, W, 3), dtype=np.float32)
        fb[:] = workflow_encoder(workflow)(scene.background).astype(np.float32)
        return fb, np.full((H, W), -1, dtype=np.int32), extras
    t0 = time.perf_counter()
    fr = build_frame(scene, soup, shading=shading, workflow=workflow, specular=specular, dtype=dtype,
                     clamp=clamp)
    extras["n_triangles_clipped"] = len(fr.parent)
    t1 = time.perf_counter()
    if backend == "drjit":
        from .fast import shade_frame_drjit
        fr = replace(fr, xyz_matrix=SRGB_TO_XYZ if workflow == "linear" and want_xyz else None)
        fb, oid, more = shade_frame_drjit(fr, kernel_timing=kernel_timing)
        extras.update(more)
    else:
        fb, oid = _shade_frame_numpy(fr)
        # window row 0 is the bottom; images have row 0 at the top
        fb, oid = fb.reshape(H, W, 3)[::-1].copy(), oid.reshape(H, W)[::-1].copy()
    t2 = time.perf_counter()
    extras.update(vertex_s=t1 - t0, pixel_s=t2 - t1)
    return fb, oid, extras


def _shade_frame_numpy(fr: Frame):
    """Visibility and per-pixel colour in numpy: (H·W, 3) float32 framebuffer, (H·W,) int32 ids."""
    W, H, dtype = fr.W, fr.H, fr.dtype
    fb = np.empty((H * W, 3), dtype=np.float32)
    fb[:] = fr.background
    oid = np.full(H * W, -1, dtype=np.int32)
    if fr.shading != "phong":
        vm = fr.mats.take(fr.vertex_object)
        front = light_points(fr.Pe, fr.Ne, vm, fr.lights, **fr.light_kw)
        back = light_points(fr.Pe, -fr.Ne, vm, fr.lights, **fr.light_kw) if fr.two_sided else front
    win = fr.win_v[fr.tri]
    XY = snap(win[..., :2])
    front_tri = signed_area2(XY[..., 0], XY[..., 1]) > 0        # counter-clockwise in window space
    tri = rasterize(win, W, H).reshape(-1)
    pix = np.nonzero(tri >= 0)[0]
    t = tri[pix]
    py, px = np.divmod(pix, W)
    lam = barycentrics(win, t, px, py)
    wts = perspective_weights(lam, fr.w_v[fr.tri[t]].astype(np.float64))
    if fr.bary is not None:
        wts = np.einsum("ni,nij->nj", wts, fr.bary[t].astype(np.float64))    # over parent vertices
    pw = wts.astype(dtype)
    vid = fr.faces[fr.parent[t]]                                               # (N, 3)
    is_front = front_tri[t]

    def interp(a):
        return pw[:, 0, None] * a[vid[:, 0]] + pw[:, 1, None] * a[vid[:, 1]] + pw[:, 2, None] * a[vid[:, 2]]

    Pe_px = interp(fr.Pe)
    if fr.shading == "phong":
        n_px = interp(fr.Ne)
        if fr.two_sided:
            n_px = np.where(is_front[:, None], n_px, -n_px)
        mat_px = fr.mats.take(fr.vertex_object[vid[:, 0]])
        prim, sec = light_points(Pe_px, n_px, mat_px, fr.lights, **fr.light_kw)
    else:
        sel = is_front[:, None] if fr.two_sided else True
        if fr.shading == "flat":
            last = vid[:, 2]                      # provoking vertex: the last (GL_LAST_VERTEX_CONVENTION)
            prim = np.where(sel, front[0][last], back[0][last])
            sec = np.where(sel, front[1][last], back[1][last])
        else:
            prim = np.where(sel, interp(front[0]), interp(back[0]))
            sec = np.where(sel, interp(front[1]), interp(back[1]))
    col = prim + sec if fr.separate_specular else prim
    fog = fr.fog
    if fog.enabled:
        c = np.abs(Pe_px[:, 2]) if fog.distance == "eye_z" else np.sqrt(np.einsum("nc,nc->n", Pe_px, Pe_px))
        col = apply_fog(col, fog_factor(c, fog.mode, fog.density, fog.start, fog.end), fr.fog_color)
    fb[pix] = col.astype(np.float32)
    oid[pix] = fr.vertex_object[vid[:, 0]].astype(np.int32)
    return fb, oid

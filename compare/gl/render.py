"""``render_gl``: OpenGL 2.1 fixed function (flat, Gouraud) or GLSL 1.20 (per-fragment Phong, and
what fixed function cannot express) into an RGBA float buffer (OSMesa, or EGL: see :mod:`.context`).

Each call creates its own context and destroys it: no GL state survives a call. The
lights are given with ``glLightfv`` while the modelview holds the view matrix, so GL itself
moves them into eye space (docs/opengl.md §3); the model matrix is baked into the mesh
positions. Fixed function is used whenever it can express the scene (Blinn specular, exponents
<= 128, eye-z fog, flat/Gouraud shading): that is the independent implementation the oracle
tests compare with. Otherwise a GLSL 1.20 program reads the same fixed-function state
(``gl_LightSource``, ``gl_FrontMaterial``, ``gl_Fog``) and evaluates the equation of
docs/opengl.md §1 per vertex or per fragment; exponents above 128, which ``glLight`` and
``glMaterial`` reject, come in as uniforms.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from compare.core.errors import InputError, RenderError
from compare.core.result import RenderResult
from compare.heuristic.render import _check_args, display_xyz, workflow_encoder
from compare.heuristic.transform import look_at, perspective
from compare.scene.features import has_specular_term
from compare.scene.meshes import scene_meshes
from compare.scene.model import Scene

from .context import FloatContext

MAX_LIGHTS = 8


def gl_available() -> tuple[bool, str]:
    """(True, "") if a float GL context can be created on this process's platform, else (False, why)."""
    try:
        with FloatContext(4, 4):
            pass
        return True, ""
    except Exception as exc:  # noqa: BLE001 - any failure to make a context means no GL here; its message says why
        return False, str(exc)


_LIGHTING_GLSL = """
uniform bool u_local_viewer;
uniform bool u_phong_spec;
uniform bool u_separate;
uniform bool u_clamp;
uniform bool u_has_spec;
uniform float u_shininess;
uniform float u_spot_exponent[NLIGHTS];

void lighting(in vec3 P, in vec3 n_in, out vec3 prim, out vec3 sec) {
    float ln = length(n_in);
    vec3 n = ln > 0.0 ? n_in / ln : vec3(0.0);
    vec3 v = u_local_viewer ? normalize(-P) : vec3(0.0, 0.0, 1.0);
    prim = gl_FrontMaterial.emission.rgb + gl_FrontMaterial.ambient.rgb * gl_LightModel.ambient.rgb;
    sec = vec3(0.0);
    for (int i = 0; i < NLIGHTS; ++i) {
        vec3 VP;
        float att = 1.0;
        if (gl_LightSource[i].position.w != 0.0) {
            vec3 d = gl_LightSource[i].position.xyz / gl_LightSource[i].position.w - P;
            float r = length(d);
            VP = r > 0.0 ? d / r : vec3(0.0);
            att = 1.0 / (gl_LightSource[i].constantAttenuation + gl_LightSource[i].linearAttenuation * r
                         + gl_LightSource[i].quadraticAttenuation * r * r);
        } else {
            VP = normalize(gl_LightSource[i].position.xyz);
        }
        if (gl_LightSource[i].spotCutoff != 180.0) {   // Mesa's spotCosCutoff reads 0 for 180
            float s = dot(-VP, normalize(gl_LightSource[i].spotDirection));
            att *= (s > gl_LightSource[i].spotCosCutoff) ? pow(max(s, 0.0), u_spot_exponent[i]) : 0.0;
        }
        float nl = dot(n, VP);
        float sp = 0.0;
        if (u_has_spec && nl > 0.0) {
            float base;
            if (u_phong_spec) {
                base = max(dot(2.0 * nl * n - VP, v), 0.0);
            } else {
                vec3 h = VP + v;
                float lh = length(h);
                base = lh > 0.0 ? max(dot(n, h / lh), 0.0) : 0.0;
            }
            // llvmpipe's pow(0, 0) is 0; the specification's 0^0 is 1.
            sp = u_shininess == 0.0 ? 1.0 : (base > 0.0 ? pow(base, u_shininess) : 0.0);
        }
        vec3 ad = gl_FrontMaterial.ambient.rgb * gl_LightSource[i].ambient.rgb
                  + max(nl, 0.0) * gl_FrontMaterial.diffuse.rgb * gl_LightSource[i].diffuse.rgb;
        vec3 spc = sp * gl_FrontMaterial.specular.rgb * gl_LightSource[i].specular.rgb;
        if (u_separate) { prim += att * ad; sec += att * spc; }
        else { prim += att * (ad + spc); }
    }
    if (u_clamp) { prim = clamp(prim, 0.0, 1.0); sec = clamp(sec, 0.0, 1.0); }
}
"""

_VS = """#version 120
#define NLIGHTS {nl}
varying vec3 vP;
varying vec3 vN;
{lighting}
void main() {{
    vP = vec3(gl_ModelViewMatrix * gl_Vertex);
    vN = gl_NormalMatrix * gl_Normal;
    gl_Position = ftransform();
#if PER_VERTEX
    vec3 p, s;
    lighting(vP, vN, p, s);
    gl_FrontColor = vec4(p, 1.0); gl_FrontSecondaryColor = vec4(s, 1.0);
    lighting(vP, -vN, p, s);
    gl_BackColor = vec4(p, 1.0); gl_BackSecondaryColor = vec4(s, 1.0);
#endif
}}
"""

_FS = """#version 120
#define NLIGHTS {nl}
varying vec3 vP;
varying vec3 vN;
uniform bool u_two_sided;
uniform int u_fog_mode;      // 0 none, 1 linear, 2 exp, 3 exp2
uniform bool u_fog_radial;
{lighting}
void main() {{
    vec3 c;
#if PER_VERTEX
    c = gl_Color.rgb + (u_separate ? gl_SecondaryColor.rgb : vec3(0.0));
#else
    vec3 p, s;
    vec3 n = (u_two_sided && !gl_FrontFacing) ? -vN : vN;
    lighting(vP, n, p, s);
    c = p + (u_separate ? s : vec3(0.0));
#endif
    if (u_fog_mode != 0) {{
        float d = u_fog_radial ? length(vP) : abs(vP.z);
        float f;
        if (u_fog_mode == 1) f = (gl_Fog.end - d) * gl_Fog.scale;
        else if (u_fog_mode == 2) f = exp(-gl_Fog.density * d);
        else f = exp(-(gl_Fog.density * d) * (gl_Fog.density * d));
        f = clamp(f, 0.0, 1.0);
        c = mix(gl_Fog.color.rgb, c, f);
    }}
    gl_FragColor = vec4(c, 1.0);
}}
"""


def _compile(GL, vs: str, fs: str) -> int:
    prog = GL.glCreateProgram()
    for src, kind in ((vs, GL.GL_VERTEX_SHADER), (fs, GL.GL_FRAGMENT_SHADER)):
        sh = GL.glCreateShader(kind)
        GL.glShaderSource(sh, src)
        GL.glCompileShader(sh)
        if not GL.glGetShaderiv(sh, GL.GL_COMPILE_STATUS):
            raise RenderError(f"GLSL compile error: {GL.glGetShaderInfoLog(sh)!r}")
        GL.glAttachShader(prog, sh)
    GL.glLinkProgram(prog)
    if not GL.glGetProgramiv(prog, GL.GL_LINK_STATUS):
        raise RenderError(f"GLSL link error: {GL.glGetProgramInfoLog(prog)!r}")
    return prog


def needs_glsl(scene: Scene, shading: str, specular: str) -> list[str]:
    """Reasons fixed function cannot draw this configuration (empty: fixed function is used)."""
    why = []
    if shading == "phong":
        why.append("per-fragment (Phong) shading")
    if specular == "phong":
        why.append("Phong (r·v) specular")
    if scene.fog.enabled and scene.fog.distance == "radial":
        why.append("per-fragment radial fog distance")
    if scene.fog.enabled and scene.fog.mode == "linear" and scene.fog.end == scene.fog.start:
        why.append("linear fog with end == start")
    if any(scene.object_material(i).shininess > 128 for i in range(len(scene.objects))):
        why.append("shininess > 128")
    if any(L.is_spot and L.spot_exponent > 128 for L in scene.lights):
        why.append("spot exponent > 128")
    return why


def render_gl(scene: Scene, *, shading: str = "gouraud", workflow: str = "linear",
              specular: str | None = None, tessellation: int | None = None, clamp: bool = True,
              dtype: str = "float32", force_glsl: bool = False, meshes=None) -> RenderResult:
    """Draw ``scene`` through OpenGL (OSMesa llvmpipe) into an RGBA float buffer.

    Parameters are those of :func:`compare.heuristic.render_heuristic`; ``dtype`` must be
    "float32" (GL's arithmetic). ``force_glsl`` uses the GLSL program even where fixed function
    would do.

    Returns
    -------
    RenderResult(renderer="gl"): ``framebuffer`` (H, W, 3) float32 row 0 at the top, ``object_id``
    (H, W) int32 from a second, unlit pass, ``xyz`` as the heuristic renderer computes it, and
    ``extras["path"]`` ("fixed-function" or "glsl") with ``extras["glsl_reasons"]``.
    """
    if dtype != "float32":
        raise InputError(f"dtype={dtype!r}: the GL backend computes in float32 (allowed: float32)")
    _check_args(shading, workflow, specular, "float32", tessellation)
    specular = specular or scene.light_model.specular
    if len(scene.lights) > MAX_LIGHTS:
        raise InputError(f"{len(scene.lights)} lights: OpenGL has at most {MAX_LIGHTS} (GL_MAX_LIGHTS)")
    t_prepare = time.perf_counter()
    if meshes is None:
        meshes = scene_meshes(scene, tessellation)
    meshes = tuple(meshes)
    prepare_s = time.perf_counter() - t_prepare          # geometry: not part of wall_s
    reasons = needs_glsl(scene, shading, specular)
    use_glsl = force_glsl or bool(reasons)
    W, H = scene.image.width, scene.image.height
    enc = workflow_encoder(workflow)
    cam = scene.camera
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y_deg, W / H, cam.near, cam.far)

    t0 = time.perf_counter()
    with FloatContext(W, H) as ctx:
        GL = ctx.GL
        t1 = time.perf_counter()
        vbo = [(np.ascontiguousarray(m.positions, dtype=np.float32),
                np.ascontiguousarray(m.normals, dtype=np.float32),
                np.ascontiguousarray(m.faces, dtype=np.uint32), int(m.object_index)) for m in meshes]
        _draw_lit(GL, scene, vbo, view, proj, enc, shading=shading, specular=specular, clamp=clamp,
                  use_glsl=use_glsl, has_spec=has_specular_term(scene))
        fb = ctx.read()[..., :3]
        t2 = time.perf_counter()
        _draw_ids(GL, vbo, view, proj)
        ids = ctx.read()[..., 0]
        renderer = GL.glGetString(GL.GL_RENDERER)
        plat = ctx.platform
    oid = np.rint(ids).astype(np.int32) - 1
    fb = np.ascontiguousarray(fb, dtype=np.float32)
    return RenderResult(
        framebuffer=fb, object_id=oid, xyz=display_xyz(fb, workflow, clamp), wall_s=t2 - t0,
        settings={"shading": shading, "workflow": workflow, "specular": specular, "tessellation": tessellation,
                      "dtype": "float32", "clamp": clamp},
        renderer="gl",
        extras={"path": "glsl" if use_glsl else "fixed-function", "glsl_reasons": reasons,
                    "context_s": t1 - t0, "draw_s": t2 - t1, "prepare_s": prepare_s, "platform": plat,
                    "gl_renderer": renderer.decode() if isinstance(renderer, bytes) else str(renderer)})


def _vec4(c, a=1.0):
    return (ctypes.c_float * 4)(*[float(x) for x in c], a)


def _setup_camera(GL, view, proj, W=None, H=None):
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadMatrixf(np.ascontiguousarray(proj.T, dtype=np.float32))
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadMatrixf(np.ascontiguousarray(view.T, dtype=np.float32))


def _draw_meshes(GL, vbo, per_object=None):
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    for P, N, F, oi in vbo:
        if per_object:
            per_object(oi)
        if len(F) == 0:
            continue
        GL.glVertexPointer(3, GL.GL_FLOAT, 0, P)
        GL.glNormalPointer(GL.GL_FLOAT, 0, N)
        GL.glDrawElements(GL.GL_TRIANGLES, F.size, GL.GL_UNSIGNED_INT, F)


def _draw_lit(GL, scene, vbo, view, proj, enc, *, shading, specular, clamp, use_glsl, has_spec):
    set_material = _setup_lit(GL, scene, view, proj, enc, shading=shading, specular=specular, clamp=clamp,
                              use_glsl=use_glsl, has_spec=has_spec)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    _draw_meshes(GL, vbo, set_material)
    GL.glUseProgram(0)
    GL.glDisable(GL.GL_VERTEX_PROGRAM_TWO_SIDE)


def _setup_lit(GL, scene, view, proj, enc, *, shading, specular, clamp, use_glsl, has_spec):
    """Set all lit-pass state (and bind the GLSL program if used); returns the per-object material setter."""
    W, H = scene.image.width, scene.image.height
    lm = scene.light_model
    GL.glViewport(0, 0, W, H)
    bg = enc(scene.background)
    GL.glClearColor(float(bg[0]), float(bg[1]), float(bg[2]), 0.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    GL.glEnable(GL.GL_DEPTH_TEST)
    GL.glDepthFunc(GL.GL_LESS)
    GL.glShadeModel(GL.GL_FLAT if shading == "flat" else GL.GL_SMOOTH)
    GL.glEnable(GL.GL_NORMALIZE)
    GL.glClampColor(GL.GL_CLAMP_VERTEX_COLOR, GL.GL_TRUE if (clamp and not use_glsl) else GL.GL_FALSE)
    _setup_camera(GL, view, proj)
    GL.glEnable(GL.GL_LIGHTING)
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, _vec4(enc(lm.ambient)))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(lm.local_viewer))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(lm.two_sided))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL,
                     GL.GL_SEPARATE_SPECULAR_COLOR if lm.separate_specular else GL.GL_SINGLE_COLOR)
    for i, L in enumerate(scene.lights):
        li = GL.GL_LIGHT0 + i
        GL.glEnable(li)
        if L.kind == "directional":
            GL.glLightfv(li, GL.GL_POSITION, _vec4([-x for x in L.direction], 0.0))
        else:
            GL.glLightfv(li, GL.GL_POSITION, _vec4(L.position, 1.0))
        for pname, c in ((GL.GL_AMBIENT, L.ambient), (GL.GL_DIFFUSE, L.diffuse),
                         (GL.GL_SPECULAR, L.specular)):
            GL.glLightfv(li, pname, _vec4(enc(c)))
        k = L.attenuation if L.is_positional else (1.0, 0.0, 0.0)
        for pname, v in zip((GL.GL_CONSTANT_ATTENUATION, GL.GL_LINEAR_ATTENUATION,
                             GL.GL_QUADRATIC_ATTENUATION), k):
            GL.glLightf(li, pname, float(v))
        d = L.spot_direction
        GL.glLightfv(li, GL.GL_SPOT_DIRECTION, (ctypes.c_float * 3)(*map(float, d)))
        GL.glLightf(li, GL.GL_SPOT_CUTOFF, float(L.spot_cutoff_deg) if L.is_spot else 180.0)
        GL.glLightf(li, GL.GL_SPOT_EXPONENT, float(min(L.spot_exponent, 128.0)) if L.is_spot else 0.0)
    fog = scene.fog
    if fog.enabled:
        GL.glEnable(GL.GL_FOG)
        GL.glFogi(GL.GL_FOG_MODE, {"linear": GL.GL_LINEAR, "exp": GL.GL_EXP, "exp2": GL.GL_EXP2}[fog.mode])
        GL.glFogf(GL.GL_FOG_DENSITY, float(fog.density))
        GL.glFogf(GL.GL_FOG_START, float(fog.start))
        GL.glFogf(GL.GL_FOG_END, float(fog.end))
        GL.glFogfv(GL.GL_FOG_COLOR, _vec4(enc(fog.color)))
    prog = None
    if use_glsl:
        nl = max(1, len(scene.lights))
        per_vertex = "1" if shading != "phong" else "0"
        lighting = _LIGHTING_GLSL.replace("NLIGHTS]", f"{nl}]")
        vs = _VS.format(nl=nl, lighting=lighting).replace("#if PER_VERTEX", f"#if {per_vertex}")
        fs = _FS.format(nl=nl, lighting=lighting).replace("#if PER_VERTEX", f"#if {per_vertex}")
        if not scene.lights:     # no light: a zero-colour light 0 keeps the loop well-defined
            GL.glEnable(GL.GL_LIGHT0)
            for pname in (GL.GL_AMBIENT, GL.GL_DIFFUSE, GL.GL_SPECULAR):
                GL.glLightfv(GL.GL_LIGHT0, pname, _vec4((0, 0, 0)))
        prog = _compile(GL, vs, fs)
        GL.glUseProgram(prog)
        if lm.two_sided and shading != "phong":
            GL.glEnable(GL.GL_VERTEX_PROGRAM_TWO_SIDE)

        def u(name):
            return GL.glGetUniformLocation(prog, name)
        GL.glUniform1i(u("u_local_viewer"), int(lm.local_viewer))
        GL.glUniform1i(u("u_phong_spec"), int(specular == "phong"))
        GL.glUniform1i(u("u_separate"), int(lm.separate_specular))
        GL.glUniform1i(u("u_clamp"), int(clamp))
        GL.glUniform1i(u("u_has_spec"), int(has_spec))
        GL.glUniform1i(u("u_two_sided"), int(lm.two_sided))
        GL.glUniform1i(u("u_fog_mode"), {"none": 0, "linear": 1, "exp": 2, "exp2": 3}[fog.mode])
        GL.glUniform1i(u("u_fog_radial"), int(fog.distance == "radial"))
        exps = [float(L.spot_exponent) for L in scene.lights] or [0.0]
        GL.glUniform1fv(u("u_spot_exponent"), len(exps), np.array(exps, dtype=np.float32))

    def set_material(oi):
        m = scene.object_material(oi)
        for pname, c in ((GL.GL_AMBIENT, m.ambient), (GL.GL_DIFFUSE, m.diffuse),
                         (GL.GL_SPECULAR, m.specular), (GL.GL_EMISSION, m.emission)):
            GL.glMaterialfv(GL.GL_FRONT_AND_BACK, pname, _vec4(enc(c)))
        GL.glMaterialf(GL.GL_FRONT_AND_BACK, GL.GL_SHININESS, float(min(m.shininess, 128.0)))
        if prog is not None:
            GL.glUniform1f(GL.glGetUniformLocation(prog, "u_shininess"), float(m.shininess))

    return set_material


def _draw_ids(GL, vbo, view, proj):
    """Second pass: object index + 1 as an unlit flat colour (exact in the float buffer)."""
    GL.glClearColor(0.0, 0.0, 0.0, 0.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    GL.glDisable(GL.GL_LIGHTING)
    GL.glDisable(GL.GL_FOG)
    GL.glClampColor(GL.GL_CLAMP_VERTEX_COLOR, GL.GL_FALSE)
    GL.glShadeModel(GL.GL_FLAT)
    _setup_camera(GL, view, proj)
    _draw_meshes(GL, vbo, lambda oi: GL.glColor3f(float(oi + 1), 0.0, 0.0))

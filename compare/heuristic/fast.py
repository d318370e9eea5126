"""The pixel stage on Dr.Jit (LLVM): visibility and shading as fused, multi-threaded kernels.

Same rules and the same kernels as the numpy path in :mod:`.render` / :mod:`.raster`:

* visibility: a per-triangle setup kernel (1/256 snapping, orientation, top-left bias, bounding
  box), then one thread per (triangle, bounding-box row) walks the row (a symbolic
  ``while_loop``) stepping the three int64 edge functions and keeps the nearest fragment with an
  atomic 64-bit minimum of (float32 depth bits << 31 | triangle index), i.e. GL_LESS with the
  first-drawn triangle winning ties; front faces first, then back faces against a snapshot;
* shading: one thread per covered pixel recomputes float64 barycentrics from the unsnapped
  window positions (the snapped ones for slivers: :func:`.raster.pixel_weights`, shared with
  the numpy backend), perspective-corrects them, and interpolates / lights / fogs with
  :func:`.lighting.light_vec` and :func:`.fog.fog_factor` running on Dr.Jit arrays.

Only this module (and :mod:`.arrays`) imports drjit, lazily.
"""

from __future__ import annotations

import time

import numpy as np

from compare.core.aligned import aligned_copy as _np

from .arrays import DrJitOps
from .fog import apply_fog, fog_factor
from .lighting import VecMaterial, light_vec
from .raster import _EMPTY, _TRI_BITS, SUBPIXEL, edge_setup, pixel_weights


def _types(dtype):
    from drjit import llvm
    return llvm.Float if dtype == np.float32 else llvm.Float64


def rasterize_drjit(win_v: np.ndarray, tri: np.ndarray, width: int, height: int):
    """Visibility on Dr.Jit, the rules of :func:`.raster.setup_triangles` / :func:`.raster.rasterize`.

    Parameters
    ----------
    win_v : (V, 3) window coordinates of the corners; tri : (T, 3) triangles (indices into win_v).

    Returns
    -------
    zbuf : (rw·rh,) UInt64 keys (depth bits << 31 | triangle), ``_EMPTY`` where uncovered, over
    the rectangle ``region`` = (rx, ry, rw, rh) of :func:`_frame_region` (pixel (x, y), window y
    up, at (y - ry)·rw + x - rx; every pixel outside it is uncovered); front : (T,) Bool,
    counter-clockwise on the snapped grid;
    stats : rows walked per pass and back faces skipped (ints); tflat : (3T,) UInt32 ``tri`` as
    given to the kernels (row-major), for the pixel stage to gather from; region : the depth
    buffer's (rx, ry, rw, rh) px.
    """
    import drjit as dr
    from drjit.llvm import Bool, Float64, Int64, UInt32, UInt64

    T = tri.shape[0]
    stats = {"front_rows": 0, "back_rows": 0, "back_faces_skipped": 0}
    if T == 0:
        return dr.full(UInt64, int(_EMPTY), 1), Bool(), stats, UInt32(), (0, 0, 1, 1)
    # the depth buffer covers the triangles' rectangle only: its clear, the hidden-face pyramid and
    # the pixel kernel's reads then scale with the object's extent on screen, not with the frame
    region = _frame_region(win_v, width, height)
    zbuf = dr.full(UInt64, int(_EMPTY), region[2] * region[3])
    if T >= 1 << _TRI_BITS:
        raise ValueError(f"too many triangles ({T}); at most {1 << _TRI_BITS}")
    wv = [Float64(_np(win_v[:, i], np.float64)) for i in range(3)]
    tflat = UInt32(_np(tri, np.uint32))                  # (T, 3) row-major, shared with the pixel stage
    ti = dr.arange(UInt32, T) * 3
    tv = [dr.gather(UInt32, tflat, ti + k) for k in range(3)]
    sub = float(SUBPIXEL)
    # snapped corners (round to nearest, as raster.snap), float64 depth
    X = [Int64(dr.round(dr.gather(Float64, wv[0], tv[k]) * sub)) for k in range(3)]
    Y = [Int64(dr.round(dr.gather(Float64, wv[1], tv[k]) * sub)) for k in range(3)]
    zw = [dr.gather(Float64, wv[2], tv[k]) for k in range(3)]
    es = edge_setup(X, Y, DrJitOps())
    A = es.area2
    front = A > 0
    half = SUBPIXEL // 2
    xmin = dr.minimum(dr.minimum(X[0], X[1]), X[2])
    xmax = dr.maximum(dr.maximum(X[0], X[1]), X[2])
    ymin = dr.minimum(dr.minimum(Y[0], Y[1]), Y[2])
    ymax = dr.maximum(dr.maximum(Y[0], Y[1]), Y[2])
    # exact in float64 (|values| < 2^53, division by a power of two): floor/ceil without sdiv rounding
    x0 = dr.maximum(Int64(dr.ceil(Float64(xmin - half) / sub)), 0)
    x1 = dr.minimum(Int64(dr.floor(Float64(xmax - half) / sub)), width - 1)
    y0 = dr.maximum(Int64(dr.ceil(Float64(ymin - half) / sub)), 0)
    y1 = dr.minimum(Int64(dr.floor(Float64(ymax - half) / sub)), height - 1)
    live = (A != 0) & (x1 >= x0) & (y1 >= y0)
    bw = UInt32(dr.select(live, x1 - x0 + 1, 0))
    bh = UInt32(dr.select(live, y1 - y0 + 1, 0))
    px0, py0 = x0 * SUBPIXEL + half, y0 * SUBPIXEL + half
    base = [es.a[k] * px0 + es.b[k] * py0 + es.c[k] + es.incl[k] for k in range(3)]
    sx = [a * SUBPIXEL for a in es.a]
    sy = [b * SUBPIXEL for b in es.b]
    inc = es.incl
    inv_area = 1.0 / Float64(dr.abs(A))
    x0u, y0u = UInt32(x0), UInt32(y0)
    dr.eval(front, bw, bh, x0u, y0u, base, sx, sy, inc, zw, inv_area)
    # One thread per (triangle, bounding-box row): large triangles spread over many threads and
    # the threads of a SIMD packet walk rows of similar length. Front faces go first; back-face
    # fragments then skip the atomic where a snapshot of the depth buffer already holds a smaller
    # key (exact: the buffer only decreases, so such a fragment can never win). For a closed
    # object seen from outside this removes half of the atomics.
    # Back faces whose nearest possible key is no smaller than the largest key over their bounding
    # box after the front pass are skipped whole (see :func:`_hidden`).
    bh_np = np.asarray(bh).astype(np.int64)
    front_np = np.asarray(front).astype(bool)
    for group in (front_np, ~front_np):
        tris = np.nonzero(group & (bh_np > 0))[0]
        name = "front" if group is front_np else "back"
        if name == "back" and len(tris):
            t = UInt32(_np(tris, np.uint32))
            g = lambda a, T=UInt32, t=t: dr.gather(T, a, t)
            hidden, tiles = _hidden(dr, zbuf, region, g(x0u), g(y0u), g(bw), g(bh),
                                    [g(z, Float64) for z in zw])
            keep = ~np.asarray(hidden).astype(bool)
            stats["back_faces_skipped"] = int(len(tris) - keep.sum())
            tris = tris[keep]
        stats[f"{name}_rows"] = int(bh_np[tris].sum())
        if len(tris) == 0:
            continue
        # back-face fragments skip the atomic where the key is >= the maximum of their 8 x 8 px
        # tile (exact: such a fragment cannot pass GL_LESS; a 1/64-size array stays in cache)
        zread = None if group is front_np else tiles
        _rows(dr, tris.astype(np.uint32), bh_np[tris], zbuf, zread, region,
              (bw, x0u, y0u, base, sx, sy, inc, zw, inv_area))
    return zbuf, front, stats, tflat, region


#: Tile sides (px) of the depth-buffer maximum pyramid: each level is the maximum over
#: TILE_STEP x TILE_STEP tiles of the one before.
TILE_LEVELS = (8, 32, 128)


def _frame_region(win_v, width, height):
    """The rectangle of the frame the depth buffer covers: the bounding box of every window-space
    corner (a superset of every triangle's pixel bounding box: a corner row that belongs to no
    output triangle can only enlarge it), widened by a pixel for the rounding of the snapped
    bounds, clipped to the frame; the whole frame when a corner is not finite. Its width is
    rounded up to a multiple of 8 (the pyramid's packet reads; columns right of the frame stay
    empty). Returns (x, y, width, height) in px.

    Every fragment lies inside it, so a depth buffer over it holds the same keys; the
    hidden-face pyramid built over it has maxima no larger than over the frame, so that test
    stays exact.
    """
    # per column: a reduction over axis 0 of the strided (V, 2) view costs ~40x more
    lo = np.array([win_v[:, k].min() for k in range(2)])
    hi = np.array([win_v[:, k].max() for k in range(2)])
    x0, y0, x1, y1 = 0, 0, width - 1, height - 1
    if np.isfinite(lo).all() and np.isfinite(hi).all():
        x0, y0 = (min(max(int(np.floor(v)) - 1, 0), n - 1) for v, n in zip(lo, (width, height)))
        x1 = max(min(int(np.ceil(hi[0])) + 1, width - 1), x0)
        y1 = max(min(int(np.ceil(hi[1])) + 1, height - 1), y0)
    return x0, y0, -(-(x1 - x0 + 1) // 8) * 8, y1 - y0 + 1


def _tile_max(dr, src, sw, sh, f, base=0, stride=None):
    """Maximum over f x f blocks of a (sh, sw) UInt64 array (row-major: element (y, x) at
    ``base + y·stride + x``, stride sw by default); the edge blocks repeat the last row/column
    (which leaves the maximum unchanged). Returns (array, width, height).

    Where every block row is an aligned run of ``f`` elements inside its array row (base and
    stride multiples of f, the last block ending inside the row), each is read as one packet of
    f values (one vector load instead of f gathers; a last block may then take in up to f - 1
    elements right of the array, which can only raise its maximum: the hidden-face test using it
    stays exact).
    """
    from drjit.llvm import ArrayXu64, UInt32, UInt64
    stride = sw if stride is None else stride
    tw, th = -(-sw // f), -(-sh // f)
    i = dr.arange(UInt32, tw * th)
    ty = i // tw
    tx = i - ty * tw
    packets = f in (2, 4, 8, 16) and base % f == 0 and stride % f == 0 and base % stride + tw * f <= stride
    m = None
    for dy in range(f):
        yy = dr.minimum(ty * f + dy, sh - 1)
        if packets:
            row = dr.gather(ArrayXu64, src, (base + yy * stride) // f + tx, shape=(f, tw * th))
            vals = [row[dx] for dx in range(f)]
        else:
            vals = [dr.gather(UInt64, src, base + yy * stride + dr.minimum(tx * f + dx, sw - 1)) for dx in range(f)]
        for v in vals:
            m = v if m is None else dr.maximum(m, v)
    dr.eval(m)
    return m, tw, th


def _hidden(dr, zbuf, region, x0u, y0u, bw, bh, zw):
    """Triangles none of whose fragments can pass the depth test against ``zbuf`` (a Bool per
    triangle given by its bounding box and vertex depths).

    Hierarchical-z: a maximum pyramid of the depth keys over 8, 32 and 128 px tiles; a triangle
    whose bounding box (bw x bh px from x0u, y0u) fits in a level's tile spans at most 2 x 2 of its
    tiles. The pyramid covers ``region`` (x, y, w, h px, :func:`_frame_region`), the depth
    buffer's rectangle. Returns (hidden, the finest level as (side, maxima, tiles per row, tile rows, region x,
    region y)).
    Its fragments' keys are at least ``lb << 31`` with lb the float32 bits of a lower bound
    of its window depth (the smallest vertex depth less 1e-12, far more than the float64 rounding
    of the interpolation, rounded down to float32, >= 0). If that is >= the maximum key of those
    tiles, every fragment's key is >= the key already at its pixel and GL_LESS rejects it: the
    skip is exact. Larger triangles are never skipped.
    """
    from drjit.llvm import Bool, Float, Float64, UInt32, UInt64
    rx, ry, sw, sh = region
    levels, src = [], zbuf
    prev = 1
    for side in TILE_LEVELS:
        src, sw, sh = _tile_max(dr, src, sw, sh, side // prev)
        levels.append((side, src, sw, sh))
        prev = side
    x0u, y0u = x0u - rx, y0u - ry                            # region coordinates (x0u >= rx, y0u >= ry)
    zmin = dr.maximum(dr.minimum(dr.minimum(zw[0], zw[1]), zw[2]) - 1e-12, 0.0)
    zf = Float(zmin)                                         # round to nearest, then one step down
    bits = dr.reinterpret_array(UInt32, zf)
    bits = dr.select((Float64(zf) > zmin) & (bits > 0), bits - 1, bits)
    lb = UInt64(bits) << _TRI_BITS
    extent = dr.maximum(bw, bh)
    hidden = Bool(False)
    for side, tmax, tw, th in levels:
        fits = (extent <= side) & (bw > 0) & (bh > 0)
        tx0, ty0 = x0u // side, y0u // side
        tx1 = dr.minimum((x0u + bw - 1) // side, tw - 1)
        ty1 = dr.minimum((y0u + bh - 1) // side, th - 1)
        m = dr.maximum(dr.maximum(dr.gather(UInt64, tmax, ty0 * tw + tx0, active=fits),
                                  dr.gather(UInt64, tmax, ty0 * tw + tx1, active=fits)),
                       dr.maximum(dr.gather(UInt64, tmax, ty1 * tw + tx0, active=fits),
                                  dr.gather(UInt64, tmax, ty1 * tw + tx1, active=fits)))
        hidden |= fits & (lb >= m)
    dr.eval(hidden)
    return hidden, (*levels[0], rx, ry)


def _rows(dr, tris, heights, zbuf, zread, region, setup):
    """Walk the bounding-box rows of triangles ``tris`` (one thread per row), atomically keeping
    the minimum (depth bits << 31 | triangle) per pixel in ``zbuf``; see :func:`rasterize_drjit`.
    ``zread``: None, or (side, maxima, tiles per row, tile rows, x, y of the tiled region) of a
    depth-key maximum over side x side px tiles that fragments must be below to try the atomic.
    ``region``: the depth buffer's rectangle (x, y, w, h px)."""
    from drjit.llvm import Float, Float64, Int64, UInt32, UInt64
    bw, x0u, y0u, base, sx, sy, inc, zw, inv_area = setup
    R = int(heights.sum())
    row_tri = np.repeat(tris, heights)
    row_y = np.arange(R, dtype=np.int64) - np.repeat(np.cumsum(heights) - heights, heights)
    t = UInt32(_np(row_tri, np.uint32))
    oy = UInt32(_np(row_y, np.uint32))
    g64 = lambda a: dr.gather(Int64, a, t)
    oyl = Int64(oy)
    e_row = [g64(base[k]) + g64(sy[k]) * oyl for k in range(3)]
    sxt = [g64(sx[k]) for k in range(3)]
    inct = [g64(inc[k]) for k in range(3)]
    zwt = [dr.gather(Float64, zw[k], t) for k in range(3)]
    inv_at = dr.gather(Float64, inv_area, t)
    bwt = dr.gather(UInt32, bw, t)
    row_y = dr.gather(UInt32, y0u, t) + oy
    row_x0 = dr.gather(UInt32, x0u, t)
    rx, ry, rw, _ = region
    row_pix = (row_y - ry) * rw + (row_x0 - rx)
    if zread is not None:
        side, tiles, tw = zread[:3]
        shift = side.bit_length() - 1                    # side is a power of two
        row_tile = ((row_y - ry) >> shift) * tw
    tid = UInt64(t)
    # A triangle is convex, so its pixels on a row form one span: bound it per edge from
    # e + sx·ox > 0 (float64 quotients, widened by one pixel for their rounding; every pixel in
    # the span is still tested exactly) and walk only that.
    start = Int64(0)
    end = Int64(bwt) - 1
    for k in range(3):
        q = Float64(e_row[k]) / Float64(sxt[k])
        start = dr.select(sxt[k] > 0, dr.maximum(start, Int64(dr.floor(-q))), start)
        end = dr.select(sxt[k] < 0, dr.minimum(end, Int64(dr.ceil(-q))), end)
        none = (sxt[k] == 0) & (e_row[k] <= 0)
        end = dr.select(none, -1, end)
    start = dr.maximum(start, 0)
    e_row = [e_row[k] + sxt[k] * start for k in range(3)]
    stop = UInt32(dr.maximum(end + 1, start))

    def cond(ox, e0, e1, e2):
        return ox < stop

    def body(ox, e0, e1, e2):
        e = (e0, e1, e2)
        inside = (e0 > 0) & (e1 > 0) & (e2 > 0)
        z = (Float64(e0 - inct[0]) * zwt[0] + Float64(e1 - inct[1]) * zwt[1]
             + Float64(e2 - inct[2]) * zwt[2]) * inv_at
        ok = inside & (z <= 1.0) & (z >= -1e-7)          # depth clipping, as in raster.rasterize
        zf = Float(dr.clip(z, 0.0, 1.0))
        key = (UInt64(dr.reinterpret_array(UInt32, zf)) << _TRI_BITS) | tid
        pix = row_pix + ox
        if zread is not None:
            ok &= key < dr.gather(UInt64, tiles, row_tile + ((row_x0 + ox - rx) >> shift), active=ok)
        # Direct atomics: the default (Expand) mode clears and reduces a private copy of the
        # depth buffer per thread, which costs more than the conflicts it avoids here
        dr.scatter_reduce(dr.ReduceOp.Min, zbuf, key, pix, active=ok, mode=dr.ReduceMode.Direct)
        return (ox + 1,) + tuple(e[k] + sxt[k] for k in range(3))

    dr.while_loop((UInt32(start), *e_row), cond, body)
    dr.eval(zbuf)


def shade_frame_drjit(fr, kernel_timing: bool = False):
    """The pixel stage of :func:`.render._render` on Dr.Jit.

    ``kernel_timing``: record Dr.Jit's kernel history for ``compile_s`` and ``kernels``. Off by
    default: recording makes every launch wait for its kernel (a 1024² frame of 4,096 triangles
    took 32 ms with it, 24 ms without, on a loaded 2-core machine).

    Returns (H, W, 3) float32 framebuffer and (H, W) int32 object ids (row 0 at the top; views of
    one (H, W, 4) buffer, see :func:`_to_numpy`), extras with
    ``front_rows``/``back_rows`` (bounding-box rows walked by the visibility passes),
    ``back_faces_skipped`` (back faces the hierarchical-z test proved hidden),
    ``compile_s`` and ``kernels`` when ``kernel_timing`` (Dr.Jit code generation + LLVM compile
    time of this call's kernels, ~0 when they came from Dr.Jit's cache; the kernel count), the wall time of each step (``lighting_s``,
    ``raster_s``, ``shade_s``) and, when ``fr.xyz_matrix`` is set (linear workflow: XYZ = M ·
    framebuffer with the colour seam's matrix), ``xyz`` (H, W, 3) float32.
    """
    import drjit as dr
    from drjit.llvm import Bool, Float, Float64, Int32, UInt32, UInt64

    timing = {}
    if kernel_timing:
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
            dr.kernel_history()                           # clear earlier entries
            t0 = time.perf_counter()
            outs, stamps = _shade(fr, dr, Bool, Float, Float64, Int32, UInt32, UInt64)
            hist = dr.kernel_history()
        timing = {"compile_s": sum(h.get("codegen_time", 0.0) + h.get("backend_time", 0.0) for h in hist) / 1e3,
                  "kernels": len(hist)}
    else:
        t0 = time.perf_counter()
        outs, stamps = _shade(fr, dr, Bool, Float, Float64, Int32, UInt32, UInt64)
    fb, oid, xyz = _to_numpy(outs, fr.H, fr.W)
    more = {} if xyz is None else {"xyz": xyz}
    non_finite = stamps.pop("non_finite")
    raster_stats = stamps.pop("raster_stats", {})
    prev, steps = t0, {}
    for k, v in stamps.items():
        steps[f"{k}_s"] = v - prev
        prev = v
    steps["non_finite"] = non_finite
    return fb, oid, {**timing, **steps, **raster_stats, **more}


def _shade(fr, dr, Bool, Float, Float64, Int32, UInt32, UInt64):
    FT = _types(fr.dtype)
    W, H = fr.W, fr.H
    npf = np.float32 if fr.dtype == np.float32 else np.float64

    def vec(a):                                          # (N, 3) numpy -> 3-tuple of FT
        return tuple(FT(_np(a[:, i], npf)) for i in range(3))

    Pe, Ne = vec(fr.Pe), vec(fr.Ne)
    vobj = UInt32(_np(fr.vertex_object, np.uint32))
    mt = fr.mats
    mtab = [vec(mt.ambient), vec(mt.diffuse), vec(mt.specular), vec(mt.emission)]
    mshin = FT(_np(mt.shininess, npf))

    def param(v):                                        # value-independent kernels (cache hits)
        return dr.opaque(FT, float(v))

    lkw = dict(fr.light_kw, param=param)

    def material(obj):
        cols = [tuple(dr.gather(FT, c[i], obj) for i in range(3)) for c in mtab]
        return VecMaterial(*cols, dr.gather(FT, mshin, obj))

    if fr.shading != "phong":
        vm = material(vobj)
        front = light_vec(Pe, Ne, vm, fr.lights, **lkw)
        if fr.two_sided:
            back = light_vec(Pe, tuple(-c for c in Ne), vm, fr.lights, **lkw)
        else:
            back = front
        dr.eval(front, back)
    dr.sync_thread()                               # kernels run asynchronously: wait, then stamp
    stamps = {"lighting": time.perf_counter()}     # wall time at the end of each evaluated step

    zbuf, front_tri, raster_stats, tflat, region = rasterize_drjit(fr.win_v, fr.tri, W, H)
    dr.eval(zbuf)
    dr.sync_thread()
    stamps["raster"] = time.perf_counter()
    inputs = _pixel_inputs(fr, dr, Bool, Float64, UInt32, Pe, Ne, vobj, mtab, mshin, lkw, param,
                           front_tri, None if fr.shading == "phong" else (front, back), tflat)
    outs, stamps = _outputs(fr, dr, Float, Int32, UInt32, UInt64, (zbuf, region), inputs, stamps)
    stamps["raster_stats"] = raster_stats
    return outs, stamps


class _QuadTable:
    """Per-element attributes interleaved in 4-wide packets, for packet gathers.

    ``channels`` (C arrays of one Dr.Jit type, each (n,)) are stored as ceil(C/4) quads per element
    in one (n·4·Q,) buffer; :meth:`fetch` reads an element's quads with Q packet gathers (one
    vector load and a transpose each) instead of C scalar gathers. The values are the stored ones
    bit for bit: only the memory layout differs.
    """

    def __init__(self, dr, quad_type, channels):
        from drjit.llvm import UInt32
        self.quad_type, self.count = quad_type, len(channels)
        self.quads = -(-self.count // 4)
        value_type = type(channels[0])
        n = dr.width(channels[0])
        padded = list(channels) + [dr.zeros(value_type, n)] * (4 * self.quads - self.count)
        self.buffer = dr.empty(value_type, 4 * self.quads * n)
        i = dr.arange(UInt32, n) * self.quads
        for q in range(self.quads):
            dr.scatter(self.buffer, quad_type(*padded[4 * q:4 * q + 4]), i + q)

    def fetch(self, dr, index):
        """The C channels (a list) of the elements at ``index`` (UInt32)."""
        out = []
        for q in range(self.quads):
            quad = dr.gather(self.quad_type, self.buffer, index * self.quads + q)
            out.extend(quad[k] for k in range(4))
        return out[:self.count]


def _vertex_channels(fr, Pe, Ne, vertex_colours):
    """Names and arrays of the per-vertex attributes the pixel kernel interpolates (``interp``)
    and, for flat shading, those it reads at the provoking vertex (``flat``)."""
    radial = fr.fog.enabled and fr.fog.distance == "radial"
    interp = {}
    if fr.shading == "phong" or radial:
        interp.update({f"P{i}": Pe[i] for i in range(3)})
    elif fr.fog.enabled:
        interp["P2"] = Pe[2]
    if fr.shading == "phong":
        interp.update({f"N{i}": Ne[i] for i in range(3)})
    flat = {}
    if vertex_colours is not None:
        front, back = vertex_colours
        sides = {"f": front, "b": back} if fr.two_sided else {"f": front}
        target = flat if fr.shading == "flat" else interp
        for side, (prim, sec) in sides.items():
            target.update({f"{side}p{i}": prim[i] for i in range(3)})
            if fr.separate_specular:
                target.update({f"{side}s{i}": sec[i] for i in range(3)})
    return interp, flat


def _tables(dr, FT, channels):
    """A :class:`_QuadTable` of the named ``channels`` (None when there are none) and their names."""
    from drjit.llvm import Array4f, Array4f64, Float
    if not channels:
        return None, ()
    quad = Array4f if FT is Float else Array4f64
    return _QuadTable(dr, quad, list(channels.values())), tuple(channels)


def _pixel_inputs(fr, dr, Bool, Float64, UInt32, Pe, Ne, vobj, mtab, mshin, lkw, param, front_tri, vertex_colours,
                  tv):
    """The per-frame arrays the pixel kernel gathers from (made once, outside the kernel), and the
    function that shades one covered pixel from its depth-buffer key (None: no triangle left
    after clipping, nothing to gather from).

    The attributes read together are packed in quads (:class:`_QuadTable`): per output triangle its
    corners and orientation, per corner its window x, y and 1/w, per vertex what the shading
    mode interpolates, per object its material (Phong shading)."""
    if fr.tri.shape[0] == 0:
        return None
    from drjit.llvm import Array4f64, Array4u
    FT = _types(fr.dtype)
    T = fr.tri.shape[0]
    ti = dr.arange(UInt32, T) * 3
    tri_table = _QuadTable(dr, Array4u, [dr.gather(UInt32, tv, ti + k) for k in range(3)]
                           + [dr.select(front_tri, UInt32(1), UInt32(0))])
    corner_table = _QuadTable(dr, Array4f64, [Float64(_np(fr.win_v[:, 0], np.float64)),
                                              Float64(_np(fr.win_v[:, 1], np.float64)),
                                              Float64(_np(1.0 / fr.w_v.astype(np.float64), np.float64))])
    Bf = None if fr.bary is None else Float64(_np(fr.bary, np.float64))
    parents = None if fr.bary is None else UInt32(_np(fr.parent, np.uint32))
    faces = None if fr.bary is None else UInt32(_np(fr.faces, np.uint32))
    interp_ch, flat_ch = _vertex_channels(fr, Pe, Ne, vertex_colours)
    interp_table, interp_names = _tables(dr, FT, interp_ch)
    flat_table, flat_names = _tables(dr, FT, flat_ch)
    mat_table = None
    if fr.shading == "phong":
        mat_table, _ = _tables(dr, FT, {f"m{j}{i}": c[i] for j, c in enumerate(mtab) for i in range(3)}
                               | {"shininess": mshin})
    dr.eval(tri_table.buffer, corner_table.buffer, *(t.buffer for t in (interp_table, flat_table, mat_table)
                                                     if t is not None))
    ops = DrJitOps()

    def shade(key, px, py):
        """Colour (3-tuple of FT) and object id of covered pixels (px, py: window pixel, y up)."""
        t = UInt32(key & ((1 << _TRI_BITS) - 1))
        PX, PY = Float64(px) + 0.5, Float64(py) + 0.5
        c0, c1, c2, front_bits = tri_table.fetch(dr, t)
        corner = [c0, c1, c2]
        cw = [corner_table.fetch(dr, corner[k]) for k in range(3)]
        X = [cw[k][0] for k in range(3)]
        Y = [cw[k][1] for k in range(3)]
        # two divisions per pixel (float64 division is slow): 1/area there, 1/w per vertex in numpy
        lam = pixel_weights(X, Y, PX, PY, ops)
        q = [lam[k] * cw[k][2] for k in range(3)]
        inv_qs = 1.0 / (q[0] + q[1] + q[2])
        wts = [qk * inv_qs for qk in q]
        if Bf is not None:
            wts = [sum(wts[k] * dr.gather(Float64, Bf, t * 9 + 3 * k + j) for k in range(3)) for j in range(3)]
        pw = [FT(wk) for wk in wts]
        if Bf is None:                   # nothing clipped: the corners are the mesh's vertices
            vid = corner
        else:
            parent = dr.gather(UInt32, parents, t)
            vid = [dr.gather(UInt32, faces, parent * 3 + j) for j in range(3)]
        is_front = front_bits != 0
        at = [{} if interp_table is None else dict(zip(interp_names, interp_table.fetch(dr, vid[j])))
              for j in range(3)]

        def interp(prefix):
            return tuple(sum(pw[j] * at[j][f"{prefix}{i}"] for j in range(3)) for i in range(3))

        # eye position: all of it for per-fragment lighting or radial fog, only z for eye-z fog
        if fr.shading == "phong" or (fr.fog.enabled and fr.fog.distance == "radial"):
            P_px = interp("P")
        else:
            P_px = (None, None, sum(pw[j] * at[j]["P2"] for j in range(3)) if fr.fog.enabled else None)
        obj = dr.gather(UInt32, vobj, vid[0])
        if fr.shading == "phong":
            n_px = interp("N")
            if fr.two_sided:
                n_px = tuple(dr.select(is_front, c, -c) for c in n_px)
            m = mat_table.fetch(dr, obj)
            mat = VecMaterial(*(tuple(m[3 * j:3 * j + 3]) for j in range(4)), m[12])
            prim, sec = light_vec(P_px, n_px, mat, fr.lights, **lkw)
        else:
            def pick(name):
                if fr.shading == "flat":      # provoking vertex: the last (GL_LAST_VERTEX_CONVENTION)
                    last = dict(zip(flat_names, flat_table.fetch(dr, vid[2])))
                    fc = tuple(last[f"f{name}{i}"] for i in range(3))
                    bc = tuple(last[f"b{name}{i}"] for i in range(3)) if fr.two_sided else fc
                else:
                    fc = interp(f"f{name}")
                    bc = interp(f"b{name}") if fr.two_sided else fc
                return tuple(dr.select(is_front, f, b) for f, b in zip(fc, bc)) if fr.two_sided else fc
            prim = pick("p")
            sec = pick("s") if fr.separate_specular else None
        col = tuple(p + s for p, s in zip(prim, sec)) if fr.separate_specular else prim
        fog = fr.fog
        if fog.enabled:
            if fog.distance == "eye_z":
                c = dr.abs(P_px[2])
            else:
                c = dr.sqrt(P_px[0] * P_px[0] + P_px[1] * P_px[1] + P_px[2] * P_px[2])
            f = fog_factor(c, fog.mode, fog.density, fog.start, fog.end, param=param)
            col = apply_fog(col, f, fr.fog_color, param=param)
        return col, obj

    return shade


def _to_numpy(outs, H, W):
    """numpy views of the pixel kernel's packed outputs (no copy): the (H, W, 3) float32
    framebuffer and (H, W) int32 ids from the (H, W, 4) buffer of (r, g, b, id bits), and the
    (H, W, 3) XYZ from the (H, W, 4) buffer of (X, Y, Z, 0), or None.

    The views are not C-contiguous (a pixel's stride is 16 bytes): a contiguous copy of the three
    arrays would cost as much as the whole kernel that wrote them.
    """
    fb4 = np.asarray(outs[0]).reshape(H, W, 4)
    xyz = None if len(outs) == 1 else np.asarray(outs[1]).reshape(H, W, 4)[..., :3]
    return fb4[..., :3], fb4[..., 3].view(np.int32), xyz


def _outputs(fr, dr, Float, Int32, UInt32, UInt64, zbuf, shade, stamps):
    """Framebuffer, ids and XYZ in one kernel over every image pixel (the full-frame stage).

    One thread per pixel in depth-buffer order (window y up: a contiguous read of its key);
    covered pixels are shaded (``shade``) inside a symbolic conditional, which the LLVM backend
    compiles to a branch, so a SIMD packet with no covered pixel skips the shading; the others take
    the background. Each thread writes its pixel's image row (row 0 at the top) as two 4-float
    packets, (r, g, b, id bits) and (X, Y, Z, 0): a packet of a power-of-two size is one
    transposed vector store, where three scattered floats are three hardware scatters (about
    3x the cost of the whole frame, measured at 1024²). No compaction of the covered pixels, no
    background fill, no separate clear, and every element of the uninitialised buffers written.
    """
    W, H = fr.W, fr.H
    from drjit.llvm import Array4f
    bg = [float(c) for c in fr.background]
    M = None if fr.xyz_matrix is None else np.asarray(fr.xyz_matrix, dtype=np.float64)
    bg_xyz = None if M is None else [float(M[r] @ np.asarray(bg)) for r in range(3)]
    N = W * H
    i = dr.arange(UInt32, N)
    y = i // W                                         # window y is up
    x = i - y * W
    zbuf, (rx, ry, rw, rh) = zbuf
    inside = (x >= rx) & (x < rx + rw) & (y >= ry) & (y < ry + rh)
    key = dr.select(inside, dr.gather(UInt64, zbuf, (y - ry) * rw + (x - rx), active=inside), int(_EMPTY))
    covered = key != int(_EMPTY)

    def covered_fn(key, x, y):
        col, obj = shade(key, x, y)
        c32 = tuple(Float(c) for c in col)
        xyz = () if M is None else tuple(c32[0] * float(M[r, 0]) + c32[1] * float(M[r, 1])
                                         + c32[2] * float(M[r, 2]) for r in range(3))
        return (*c32, *xyz, Int32(obj))

    def background_fn(key, x, y):
        vals = bg + ([] if bg_xyz is None else bg_xyz)
        return (*(dr.full(Float, v, dr.width(key)) for v in vals), dr.full(Int32, -1, dr.width(key)))

    if shade is None:
        out = background_fn(key, x, y)
    else:
        out = dr.if_stmt((key, x, y), covered, covered_fn, background_fn,
                         rv_labels=tuple(f"o{k}" for k in range(7 if M is not None else 4)))
    row = (H - 1) - y
    dst = row * W + x
    ids = out[-1]
    fb = dr.empty(Float, 4 * N)
    dr.scatter(fb, Array4f(out[0], out[1], out[2], dr.reinterpret_array(Float, ids)), dst)
    targets = [fb]
    if M is not None:
        xyz_t = dr.empty(Float, 4 * N)
        dr.scatter(xyz_t, Array4f(out[3], out[4], out[5], 0.0), dst)
        targets.append(xyz_t)
    # non-finite pixels, counted in the same kernel (an atomic add only where one occurs)
    bad_count = dr.zeros(UInt32, 1)
    bad = covered & ~(dr.isfinite(out[0]) & dr.isfinite(out[1]) & dr.isfinite(out[2]))
    dr.scatter_reduce(dr.ReduceOp.Add, bad_count, UInt32(1), UInt32(0), active=bad)
    dr.eval(targets, bad_count)
    dr.sync_thread()
    stamps["shade"] = time.perf_counter()
    bg_bad = 0
    if not np.isfinite(bg).all():
        bg_bad = N - int(np.count_nonzero(np.asarray(covered)))
    stamps["non_finite"] = int(bad_count[0]) + bg_bad
    return targets, stamps

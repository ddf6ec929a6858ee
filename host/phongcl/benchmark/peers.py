"""Peers: what a Python user would pick instead of phongcl, on the same G-buffer and lights.

    numpy   phongcl.reference.shade: float64 NumPy, one light at a time over the whole image
    numba   one loop over pixels, @njit(parallel=True, fastmath=True), float32 inputs
    drjit   Dr.Jit's LLVM backend, array code written like the NumPy reference (an optional extra)

Each peer is split into `prepare` (moving inputs into the peer's own form: not timed, like the
upload before an OpenCL kernel) and `run` (the shading: timed). Every peer's output is checked
against the reference (`check`) before it is timed. All peers evaluate the model of
phongcl.reference in world space, without fog and without per-pixel albedo/specular passes (the
benchmark's spheres G-buffer has neither); `prepare` refuses a scene that needs more.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import reference
from ..gbuffer import GBuffer
from ..scene import Scene
from ..shading import scene_materials

KINDS = ("directional", "point", "spot", "warn")
# Columns of the packed light table (float32, one row per light, world space).
L_KIND, L_POS, L_AXIS, L_COLOUR, L_ATT, L_RANGE, L_COS_OUTER, L_COS_INNER, L_EXPONENT, L_FLAP_SOFT, \
    L_FRAME_X, L_FRAME_Y, L_FLAPS = 0, 1, 4, 7, 10, 13, 14, 15, 16, 17, 18, 21, 24
LIGHT_COLUMNS = 30


class PeerUnavailable(RuntimeError):
    """The peer's package is not installed (it is an optional `bench` extra)."""


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def pack_lights(scene: Scene) -> np.ndarray:
    """The scene's lights as rows of LIGHT_COLUMNS float32, world space, cone cosines precomputed."""
    rows = np.zeros((len(scene.lights), LIGHT_COLUMNS), np.float64)
    for k, light in enumerate(scene.lights):
        row = rows[k]
        axis = _unit(light.direction)
        row[L_KIND] = KINDS.index(light.type)
        row[L_POS:L_POS + 3] = light.position
        row[L_AXIS:L_AXIS + 3] = axis
        row[L_COLOUR:L_COLOUR + 3] = np.asarray(light.color) * light.intensity
        row[L_ATT:L_ATT + 3] = light.attenuation
        row[L_RANGE] = light.range
        row[L_COS_OUTER] = math.cos(math.radians(light.half_angle))
        row[L_COS_INNER] = math.cos(math.radians(light.half_angle - light.softness))
        row[L_EXPONENT] = light.exponent
        row[L_FLAP_SOFT] = light.flap_softness
        if light.type == "warn":
            up = np.asarray(light.up, np.float64)
            fy = _unit(up - np.dot(up, axis) * axis)
            row[L_FRAME_X:L_FRAME_X + 3] = np.cross(fy, axis)
            row[L_FRAME_Y:L_FRAME_Y + 3] = fy
            row[L_FLAPS:L_FLAPS + 6] = (*light.flaps.x, *light.flaps.y, *light.flaps.z)
    return rows.astype(np.float32)


@dataclass
class Inputs:
    """A G-buffer and scene flattened for the peers: (n, 3) float32 world P and unit N, per-pixel
    material terms, lights, camera."""
    shape: tuple
    P: np.ndarray
    N: np.ndarray
    hit: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray
    lights: np.ndarray
    ambient: np.ndarray
    background: np.ndarray
    eye: np.ndarray
    camera_z: np.ndarray
    phong: bool
    local: bool
    scene: Scene


def flatten(scene: Scene, gbuffer: GBuffer) -> Inputs:
    if scene.fog.mode != "none" or gbuffer.albedo is not None or gbuffer.specular is not None:
        raise ValueError("the peers implement the benchmark's model only: no fog, no albedo/specular passes")
    if gbuffer.space != "world":
        raise ValueError("the peers take world-space G-buffers (the procedural ones)")
    materials = scene_materials(scene, gbuffer)
    mat = gbuffer.matid.reshape(-1) if gbuffer.matid is not None else np.zeros(gbuffer.alpha.size, np.int32)
    table = lambda attr: np.array([getattr(m, attr) for m in materials], np.float32)[mat]  # noqa: E731
    N = gbuffer.normal.reshape(-1, 3).astype(np.float32)
    length = np.linalg.norm(N, axis=-1, keepdims=True)
    N = np.divide(N, length, out=np.zeros_like(N), where=length > 0)
    cam = scene.camera.world_from_camera()
    return Inputs(shape=gbuffer.shape, P=np.ascontiguousarray(gbuffer.position.reshape(-1, 3), np.float32),
                  N=np.ascontiguousarray(N), hit=np.ascontiguousarray(gbuffer.hit.reshape(-1)),
                  ka=table("ka"), kd=table("kd"), ks=table("ks"), emission=table("emission"),
                  shininess=table("shininess"), lights=pack_lights(scene),
                  ambient=np.asarray(scene.shading.ambient, np.float32),
                  background=np.asarray(scene.shading.background, np.float32),
                  eye=cam[:3, 3].astype(np.float32), camera_z=_unit(cam[:3, 2]).astype(np.float32),
                  phong=scene.shading.specular == "phong", local=scene.shading.viewer == "local", scene=scene)


# --- NumPy: the reference itself ---------------------------------------------------------------

class NumpyPeer:
    name = "numpy"
    description = "phongcl.reference (NumPy, float64)"

    def prepare(self, scene: Scene, gbuffer: GBuffer):
        return scene, gbuffer

    def run(self, prepared) -> np.ndarray:
        scene, gbuffer = prepared
        return reference.shade(scene, gbuffer)


# --- Numba -------------------------------------------------------------------------------------

_NUMBA_KERNEL = None


def _numba_kernel():
    global _NUMBA_KERNEL
    if _NUMBA_KERNEL is not None:
        return _NUMBA_KERNEL
    try:
        import numba
    except ImportError as exc:
        raise PeerUnavailable("numba is not installed (pip install 'phongcl[bench]')") from exc
    except Exception as exc:               # noqa: BLE001 - an installed numba that cannot load (llvmlite)
        raise PeerUnavailable(f"numba cannot run here: {str(exc).strip().splitlines()[0][:200]}") from exc

    @numba.njit(parallel=True, fastmath=True, cache=True)
    def shade_pixels(P, N, hit, ka, kd, ks, emission, shininess, lights, ambient, background, eye, camz,
                     phong, local, out):
        n = P.shape[0]
        for i in numba.prange(n):
            if not hit[i]:
                out[i, 0] = background[0]
                out[i, 1] = background[1]
                out[i, 2] = background[2]
                out[i, 3] = 0.0
                continue
            px, py, pz = P[i, 0], P[i, 1], P[i, 2]
            nx, ny, nz = N[i, 0], N[i, 1], N[i, 2]
            if local:
                vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
                inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
                vx, vy, vz = vx * inv, vy * inv, vz * inv
            else:
                vx, vy, vz = camz[0], camz[1], camz[2]
            ndotv = nx * vx + ny * vy + nz * vz
            ns = shininess[i]
            dr = dg = db = 0.0
            sr = sg = sb = 0.0
            for k in range(lights.shape[0]):
                lt = lights[k]
                kind = int(lt[0])
                if kind == 0:
                    lx, ly, lz = -lt[4], -lt[5], -lt[6]
                    factor = 1.0
                else:
                    qx, qy, qz = lt[1] - px, lt[2] - py, lt[3] - pz
                    d = math.sqrt(qx * qx + qy * qy + qz * qz)
                    if d > lt[13]:
                        continue
                    lx, ly, lz = qx / d, qy / d, qz / d
                    factor = 1.0 / (lt[10] + lt[11] * d + lt[12] * d * d)
                    if kind >= 2:
                        cos_axis = -(lx * lt[4] + ly * lt[5] + lz * lt[6])
                        e0, e1 = lt[14], lt[15]
                        if e1 == e0:
                            edge = 1.0 if cos_axis >= e0 else 0.0
                        else:
                            t = min(max((cos_axis - e0) / (e1 - e0), 0.0), 1.0)
                            edge = t * t * (3.0 - 2.0 * t)
                        if edge <= 0.0:
                            continue
                        if lt[16] > 0.0:
                            edge *= max(cos_axis, 0.0) ** lt[16]
                        factor *= edge
                    if kind == 3:
                        soft = lt[17]
                        ox, oy, oz = -qx, -qy, -qz          # P relative to the light
                        for axis in range(3):
                            if axis == 0:
                                q = ox * lt[18] + oy * lt[19] + oz * lt[20]
                            elif axis == 1:
                                q = ox * lt[21] + oy * lt[22] + oz * lt[23]
                            else:
                                q = ox * lt[4] + oy * lt[5] + oz * lt[6]
                            lo, hi = lt[24 + 2 * axis], lt[25 + 2 * axis]
                            if soft > 0.0:
                                a = min(max((q - lo) / soft, 0.0), 1.0)
                                b = min(max((hi - q) / soft, 0.0), 1.0)
                                factor *= a * a * (3.0 - 2.0 * a) * b * b * (3.0 - 2.0 * b)
                            elif q < lo or q > hi:
                                factor = 0.0
                ndotl = nx * lx + ny * ly + nz * lz
                if ndotl <= 0.0:
                    continue
                if phong:
                    c = 2.0 * ndotl * ndotv - (lx * vx + ly * vy + lz * vz)
                else:
                    hx, hy, hz = lx + vx, ly + vy, lz + vz
                    inv = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
                    c = (nx * hx + ny * hy + nz * hz) * inv
                s = c ** ns if c > 0.0 else 0.0
                fd = factor * ndotl
                fs = factor * s
                dr += fd * lt[7]
                dg += fd * lt[8]
                db += fd * lt[9]
                sr += fs * lt[7]
                sg += fs * lt[8]
                sb += fs * lt[9]
            out[i, 0] = emission[i, 0] + ka[i, 0] * ambient[0] + kd[i, 0] * dr + ks[i, 0] * sr
            out[i, 1] = emission[i, 1] + ka[i, 1] * ambient[1] + kd[i, 1] * dg + ks[i, 1] * sg
            out[i, 2] = emission[i, 2] + ka[i, 2] * ambient[2] + kd[i, 2] * db + ks[i, 2] * sb
            out[i, 3] = 1.0

    _NUMBA_KERNEL = shade_pixels
    return shade_pixels


class NumbaPeer:
    name = "numba"
    description = "Numba @njit(parallel=True, fastmath=True), float32"

    def __init__(self):
        self.kernel = _numba_kernel()

    def prepare(self, scene: Scene, gbuffer: GBuffer):
        x = flatten(scene, gbuffer)
        return x, np.empty((x.P.shape[0], 4), np.float32)

    def run(self, prepared) -> np.ndarray:
        x, out = prepared
        self.kernel(x.P, x.N, x.hit, x.ka, x.kd, x.ks, x.emission, x.shininess, x.lights, x.ambient,
                    x.background, x.eye, x.camera_z, x.phong, x.local, out)
        return out.reshape(x.shape + (4,))


# --- Dr.Jit ------------------------------------------------------------------------------------

class DrJitPeer:
    """Dr.Jit (LLVM backend), written as a user would port the NumPy reference: array code, one
    Python loop over lights; Dr.Jit traces it and compiles one fused kernel (cached by its trace)."""
    name = "drjit"
    description = "Dr.Jit LLVM backend, array code like the reference, float32"

    def __init__(self):
        try:
            import drjit as dr
            from drjit.llvm import Array3f, Float
        except ImportError as exc:
            raise PeerUnavailable("drjit is not installed (pip install drjit)") from exc
        except Exception as exc:           # noqa: BLE001 - e.g. its LLVM backend without libLLVM
            raise PeerUnavailable(f"drjit cannot run here: {str(exc).strip().splitlines()[0][:200]}") from exc
        self.dr, self.Float, self.Array3f = dr, Float, Array3f

    def prepare(self, scene: Scene, gbuffer: GBuffer):
        x = flatten(scene, gbuffer)
        F, A3 = self.Float, self.Array3f
        # Dr.Jit's own record of each kernel launch (execution_time, ms): its kernel time beside the
        # call's wall time, which also holds the Python trace and the copies out to NumPy.
        self.dr.set_flag(self.dr.JitFlag.KernelHistory, True)
        self.last_kernel_s = None
        vec = lambda a: A3(F(a[:, 0]), F(a[:, 1]), F(a[:, 2]))  # noqa: E731
        arrays = {"P": vec(x.P), "N": vec(x.N), "hit": F(x.hit.astype(np.float32)), "ka": vec(x.ka), "kd": vec(x.kd),
                  "ks": vec(x.ks), "emission": vec(x.emission), "ns": F(x.shininess)}
        self.dr.eval(arrays)
        return x, arrays

    def run(self, prepared) -> np.ndarray:
        dr, F, A3 = self.dr, self.Float, self.Array3f
        x, a = prepared
        P, N = a["P"], a["N"]
        eye = A3(*map(float, x.eye))
        V = dr.normalize(eye - P) if x.local else A3(*map(float, x.camera_z))
        diffuse = A3(0.0)
        specular = A3(0.0)

        # max and clip as selects: Dr.Jit's maximum lowers to LLVM's fmaximum, which LLVM 15's x86
        # backend (the system libLLVM Dr.Jit loads) cannot select: it aborted the process.
        def at_least(v, lo):
            return dr.select(v > lo, v, lo)

        def clip01(v):
            return dr.select(v < 0.0, 0.0, dr.select(v > 1.0, 1.0, v))

        def smooth(e0, e1, v):
            if e0 == e1:
                return dr.select(v >= e0, 1.0, 0.0)
            t = clip01((v - e0) / (e1 - e0))
            return t * t * (3.0 - 2.0 * t)

        def window(lo, hi, soft, q):
            if soft > 0:
                u = clip01((q - lo) / soft)
                w = clip01((hi - q) / soft)
                return u * u * (3.0 - 2.0 * u) * w * w * (3.0 - 2.0 * w)
            return dr.select((q >= lo) & (q <= hi), 1.0, 0.0)

        for row in x.lights.astype(np.float64).tolist():           # Python floats: Dr.Jit literals
            kind = int(row[L_KIND])
            axis = A3(*row[L_AXIS:L_AXIS + 3])
            colour = A3(*row[L_COLOUR:L_COLOUR + 3])
            if kind == 0:
                L = -axis
                factor = F(1.0)
            else:
                to_light = A3(*row[L_POS:L_POS + 3]) - P
                d = dr.norm(to_light)
                L = to_light / d
                a0, a1, a2 = row[L_ATT:L_ATT + 3]
                factor = dr.select(d > row[L_RANGE], 0.0, 1.0 / (a0 + a1 * d + a2 * d * d))
                if kind >= 2:
                    cos_axis = -dr.dot(L, axis)
                    factor = factor * smooth(row[L_COS_OUTER], row[L_COS_INNER], cos_axis)
                    if row[L_EXPONENT] > 0:
                        factor = factor * dr.power(at_least(cos_axis, 0.0), float(row[L_EXPONENT]))
                if kind == 3:
                    q = P - A3(*row[L_POS:L_POS + 3])
                    soft = row[L_FLAP_SOFT]
                    fl = row[L_FLAPS:L_FLAPS + 6]
                    factor = factor * window(fl[0], fl[1], soft, dr.dot(q, A3(*row[L_FRAME_X:L_FRAME_X + 3])))
                    factor = factor * window(fl[2], fl[3], soft, dr.dot(q, A3(*row[L_FRAME_Y:L_FRAME_Y + 3])))
                    factor = factor * window(fl[4], fl[5], soft, dr.dot(q, axis))
            n_dot_l = dr.dot(N, L)
            lit = n_dot_l > 0.0
            if x.phong:
                c = 2.0 * n_dot_l * dr.dot(N, V) - dr.dot(L, V)
            else:
                c = dr.dot(N, dr.normalize(L + V))
            s = dr.select(lit & (c > 0.0), dr.power(at_least(c, 1e-30), a["ns"]), 0.0)
            diffuse += colour * (factor * dr.select(lit, n_dot_l, 0.0))
            specular += colour * (factor * s)
        ambient = A3(*map(float, x.ambient))
        colour = a["emission"] + a["ka"] * ambient + a["kd"] * diffuse + a["ks"] * specular
        hit = a["hit"] > 0.5
        background = A3(*map(float, x.background))
        out = dr.select(hit, colour, background)
        dr.kernel_history()                                        # drop earlier entries
        dr.eval(out)
        launches = [k for k in dr.kernel_history() if k.get("type") == dr.KernelType.JIT]
        self.last_kernel_s = sum(k.get("execution_time", 0.0) for k in launches) * 1e-3 if launches else None
        rgba = np.empty((x.P.shape[0], 4), np.float32)
        rgba[:, 0], rgba[:, 1], rgba[:, 2] = out.x.numpy(), out.y.numpy(), out.z.numpy()
        rgba[:, 3] = x.hit
        return rgba.reshape(x.shape + (4,))


PEERS = {"numpy": NumpyPeer, "numba": NumbaPeer, "drjit": DrJitPeer}


def make_peer(name: str):
    """A peer by name; raises PeerUnavailable when its optional package is missing."""
    return PEERS[name]()


def max_error(result: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """(max |result - ref| over RGB, that divided by the reference's largest RGB value)."""
    diff = float(np.max(np.abs(result[..., :3].astype(np.float64) - ref[..., :3])))
    return diff, diff / max(float(np.max(np.abs(ref[..., :3]))), 1e-30)


# A float32 peer may differ from the float64 reference by rounding amplified by ns (up to 256).
PEER_TOLERANCE = 1e-3       # relative to the image's largest value


def check(peer, scene: Scene, gbuffer: GBuffer, tolerance: float = PEER_TOLERANCE) -> tuple[float, float]:
    """Run a peer on (a G-buffer, usually subsampled) and compare with the reference; raises
    AssertionError past `tolerance`. Returns (max abs error, relative error)."""
    ref = reference.shade(scene, gbuffer)
    got = peer.run(peer.prepare(scene, gbuffer))
    if got.shape != ref.shape:
        raise AssertionError(f"{peer.name}: output shape {got.shape}, reference {ref.shape}")
    if not np.array_equal(got[..., 3], ref[..., 3]):
        raise AssertionError(f"{peer.name}: alpha (coverage) differs from the reference")
    absolute, relative = max_error(got, ref)
    if not relative <= tolerance:
        raise AssertionError(f"{peer.name}: max error {absolute:.3g} ({relative:.3g} of the image maximum) "
                             f"exceeds {tolerance:g} against phongcl.reference")
    return absolute, relative

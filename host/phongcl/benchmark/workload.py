"""Benchmark workloads: the procedural `spheres` G-buffer and seeded, deterministic lights.

Every number the suite reports is for one `Case`: a shading variant (specular model, viewer,
pow implementation), a light kind and count, a resolution and a shininess. The same case gives
the same G-buffer and the same lights on every run and machine (fixed seeds, generated with
NumPy's PCG64), so results compare across runs.

Scene (world space, +Y up, ground at y = -1): the camera of scenes/spheres.toml, 24 spheres
at z in [-14, -4]. Lights sit above the spheres (x in [-7, 7], y in [0.5, 5], z in [-15, -3]);
spots and Warn lights aim at a point on the ground. The total intensity is split over the lights
so that the picture keeps about the same brightness whatever the count.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ..gbuffer import GBuffer, procedural
from ..scene import UNBOUNDED, Scene, parse_scene

LIGHT_KINDS = ("directional", "point", "spot", "warn")     # the model x viewer x kind sweeps
STREAMS = LIGHT_KINDS + ("goniometric",)                     # each kind's random stream (light_dicts)
CAMERA = {"position": [0.0, 0.0, 0.0], "look_at": [0.0, -0.15, -1.0], "fov_y": 60.0}
GBUFFER_SEED = 7
LIGHT_SEED = 2024
FINITE_RANGE = 5.0          # world units: a light's range when a case asks for finite ranges


@dataclass(frozen=True)
class Case:
    """One benchmark case. shininess None keeps the G-buffer's own materials (ns of 8..256)."""
    specular: str = "blinn"      # "phong" (R) | "blinn" (H)
    viewer: str = "local"        # "local" | "infinite"
    kind: str = "point"          # light kind, all lights of one kind
    lights: int = 16
    width: int = 512
    height: int = 512
    shininess: float | None = None
    pow: str = "exp2"
    ranged: bool = False         # finite light ranges (FINITE_RANGE) instead of unbounded
    engine: str = "auto"         # [shading] engine: "auto" (fast where supported), "fast", "simple"

    @property
    def pixels(self) -> int:
        return self.width * self.height

    @property
    def pixel_lights(self) -> int:
        return self.width * self.height * self.lights

    @property
    def id(self) -> str:
        ns = "mixed" if self.shininess is None else f"{self.shininess:g}"
        rng = "-ranged" if self.ranged else ""
        engine = "" if self.engine == "auto" else f"-{self.engine}"
        return (f"{self.specular}-{self.viewer}-{self.kind}{self.lights}-{self.width}x{self.height}"
                f"-ns{ns}-{self.pow}{rng}{engine}")

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "Case":
        names = cls.__dataclass_fields__
        return cls(**{k: v for k, v in data.items() if k in names})


# The goniometric lights' table (an inline `distribution`, phongcl.ies): a spot-like beam, oval
# (wider toward C90), sampled as IES files often are: 0.5 degree steps in the beam, 2.5 beyond,
# quadrant-symmetric (C 0-90 every 15 degrees). Peak 800 cd.
GONIO_VERTICAL = [0.5 * k for k in range(60)] + [30.0 + 2.5 * k for k in range(25)]
GONIO_HORIZONTAL = [15.0 * k for k in range(7)]


def goniometric_distribution() -> dict:
    g, c = np.meshgrid(np.radians(GONIO_VERTICAL), np.radians(GONIO_HORIZONTAL))
    candela = 800.0 * np.cos(g) ** 8 * (1.0 + 0.5 * np.sin(c) ** 2) / 1.5
    return {"vertical": list(GONIO_VERTICAL), "horizontal": list(GONIO_HORIZONTAL),
            "candela": [[float(x) for x in row] for row in candela]}


def _unit(v) -> list:
    v = np.asarray(v, np.float64)
    return list(map(float, v / np.linalg.norm(v)))


def light_dicts(kind: str, count: int, *, seed: int = LIGHT_SEED, ranged: bool = False) -> list[dict]:
    """`count` lights of one kind as scene-file tables (phongcl/1), deterministic for (kind, seed).

    Each kind draws from its own stream, and light k is the same whatever the count, so the
    first 16 of 64 lights are the 16 lights of the 16-light case. Goniometric lights (not in the
    model x kind sweeps: no peer or FLOP count has their table lookup) aim like spot lights and
    share one table (goniometric_distribution)."""
    rng = np.random.default_rng([seed, STREAMS.index(kind)])
    draws = rng.uniform(size=(count, 12))
    share = 1.0 / max(count, 1)
    out = []
    for u in draws:
        colour = [0.4 + 0.6 * float(c) for c in u[0:3]]
        position = [-7.0 + 14.0 * u[3], 0.5 + 4.5 * u[4], -15.0 + 12.0 * u[5]]
        target = [-6.0 + 12.0 * u[6], -1.0, -14.0 + 10.0 * u[7]]
        light: dict = {"type": kind, "color": colour}
        if kind == "directional":
            light["direction"] = _unit([u[6] - 0.5, -0.3 - 0.7 * u[7], u[8] - 0.5])
            light["intensity"] = 1.2 * share
        else:
            light["position"] = [float(p) for p in position]
            light["attenuation"] = [1.0, 0.0, 0.15]
            light["intensity"] = 12.0 * share
            if ranged:
                light["range"] = FINITE_RANGE
        if kind == "goniometric":
            light["direction"] = _unit(np.subtract(target, position))
        if kind in ("spot", "warn"):
            light["direction"] = _unit(np.subtract(target, position))
            light["exponent"] = float(2.0 + 14.0 * u[9])
            light["softness"] = 5.0
            light["intensity"] = 30.0 * share
        if kind == "spot":
            light["cutoff"] = float(30.0 + 20.0 * u[10])
        if kind == "warn":
            light["cone"] = float(40.0 + 20.0 * u[10])
            light["up"] = [0.0, 0.0, -1.0]           # never parallel: every axis points downward
            half = 1.5 + 1.5 * float(u[11])
            light["flaps"] = {"x": [-half, half], "y": [-half, half], "z": [0.1, 30.0]}
            light["flap_softness"] = 0.5
        if kind == "goniometric":
            light["up"] = [0.0, 0.0, -1.0]
            light["intensity"] = 30.0 * share / 800.0     # as bright as a spot light at the beam's peak
            light["distribution"] = goniometric_distribution()
        out.append(light)
    return out


def scene_dict(case: Case, *, seed: int = LIGHT_SEED) -> dict:
    """The case as a phongcl/1 scene document."""
    return {
        "format": "phongcl/1",
        "camera": dict(CAMERA),
        "gbuffer": {"procedural": "spheres", "width": case.width, "height": case.height, "seed": GBUFFER_SEED},
        "shading": {"specular": case.specular, "viewer": case.viewer, "pow": case.pow,
                    "ambient": [0.05, 0.05, 0.05], **({} if case.engine == "auto" else {"engine": case.engine})},
        "lights": light_dicts(case.kind, case.lights, seed=seed, ranged=case.ranged),
    }


def scene_toml(case: Case, *, seed: int = LIGHT_SEED, gbuffer: dict | None = None) -> str:
    """The case as the text of a phongcl/1 scene file (for runs of the `phongcl shade` command);
    `gbuffer` replaces its [gbuffer] table (e.g. {"path": "file.exr"})."""
    import json

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):                       # an inline table (Warn flaps)
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(float(v)) if isinstance(v, float) else str(v)

    doc = scene_dict(case, seed=seed)
    if gbuffer is not None:
        doc["gbuffer"] = dict(gbuffer)
    lines = [f"format = {value(doc['format'])}"]
    for table in ("camera", "gbuffer", "shading"):
        lines.append(f"[{table}]")
        lines += [f"{k} = {value(v)}" for k, v in doc[table].items()]
    for light in doc["lights"]:
        lines.append("[[lights]]")
        lines += [f"{k} = {value(v)}" for k, v in light.items()]
    return "\n".join(lines) + "\n"


def make_scene(case: Case, gbuffer: GBuffer | None = None) -> Scene:
    """The Scene of a case. With a fixed shininess, the G-buffer's materials are copied with it."""
    scene = parse_scene(scene_dict(case), source=f"<bench case {case.id}>")
    if case.shininess is not None:
        if gbuffer is None or gbuffer.materials is None:
            raise ValueError("a fixed shininess needs the procedural G-buffer (its material table)")
        scene = replace(scene, materials=tuple(replace(m, shininess=float(case.shininess))
                                               for m in gbuffer.materials))
    return scene


_GBUFFERS: dict[tuple, GBuffer] = {}


def make_gbuffer(width: int, height: int, device=None) -> GBuffer:
    """The spheres G-buffer at a size (world space), cached; only the last size is kept (a 4K one
    holds ~300 MB)."""
    key = (width, height, str(device))
    gb = _GBUFFERS.get(key)
    if gb is None:
        _GBUFFERS.clear()
        scene = parse_scene({"camera": dict(CAMERA), "gbuffer": {"procedural": "spheres"}})
        gb = _GBUFFERS[key] = procedural("spheres", width, height, scene.camera, GBUFFER_SEED, device=device)
    return gb


def subsample(gbuffer: GBuffer, step: int) -> GBuffer:
    """Every `step`-th row of a G-buffer: a cheap, still representative set of pixels for checking
    a result against the float64 reference."""
    if step <= 1:
        return gbuffer
    take = lambda a: None if a is None else np.ascontiguousarray(a[::step])  # noqa: E731
    return replace(gbuffer, position=take(gbuffer.position), normal=take(gbuffer.normal), alpha=take(gbuffer.alpha),
                   albedo=take(gbuffer.albedo), specular=take(gbuffer.specular), matid=take(gbuffer.matid))


def rows_step(gbuffer: GBuffer, lights: int, budget: float = 2e6) -> int:
    """A row step keeping the reference check near `budget` pixel-lights."""
    h, w = gbuffer.shape
    return max(1, int(np.ceil(h * w * max(lights, 1) / budget)))


__all__ = ["Case", "LIGHT_KINDS", "UNBOUNDED", "light_dicts", "make_gbuffer", "make_scene", "rows_step",
           "scene_dict", "scene_toml", "subsample"]


def lobe_fractions(case: Case, step: int = 8, device=None) -> dict:
    """Of the lit pixel-lights (N.L > 0, light factor > 0) of a case, the fraction where Phong's
    V.R > 0 and where Blinn's N.H > 0, from phongcl.reference on every `step`-th row. Where the base
    is <= 0 the kernels skip x^ns, so this explains timings that FLOP counts do not: N.H > 0 holds
    whenever N.L > 0 and N.V > 0, while V.R > 0 fails on much of the lit side."""
    from ..reference import _normalize, light_terms

    gb = subsample(make_gbuffer(case.width, case.height, device=device), step)
    scene = make_scene(case, gb)
    cam = scene.camera.world_from_camera()
    P = gb.position.astype(np.float64)
    N = gb.normal.astype(np.float64)
    hit = gb.hit
    length = np.linalg.norm(N, axis=-1, keepdims=True)
    N = np.divide(N, length, out=np.zeros_like(N), where=length > 0)
    if case.viewer == "local":
        V = _normalize(np.where(hit[..., None], cam[:3, 3] - P, cam[:3, 2]))
    else:
        V = np.broadcast_to(cam[:3, 2] / np.linalg.norm(cam[:3, 2]), P.shape)
    lit = phong = blinn = 0
    for light in scene.lights:
        factor, _, is_lit, base_h = light_terms(scene.with_overrides(specular="blinn"), light, P, N, V)
        _, _, _, base_r = light_terms(scene.with_overrides(specular="phong"), light, P, N, V)
        mask = is_lit & hit & (factor > 0)
        lit += int(mask.sum())
        phong += int((mask & (base_r > 0)).sum())
        blinn += int((mask & (base_h > 0)).sum())
    return {"lit": lit, "phong_positive": phong / max(lit, 1), "blinn_positive": blinn / max(lit, 1)}

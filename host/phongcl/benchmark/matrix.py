"""The cases of each preset. The whole matrix of the issue is
specular {phong, blinn} x viewer {local, infinite} x light kind {directional, point, spot, warn}
x lights {1, 4, 16, 64, 256} x resolution {512x512, 1920x1080, 3840x2160} x shininess
{8, 32, 128, 256} x pow {pow, powr, native_powr, exp2, squaring, schlick}: 5760 cases, days on a
2-core CPU. The presets cover it with sweeps that each vary a few axes around a fixed centre
(1920x1080 or 512x512, 16 point lights, local viewer, exp2, the G-buffer's mixed shininess,
[shading] engine "auto": phongcl.fast where it supports the case, else the readable kernel):
R/H pairs (both models in alternating rounds) answer "is H cheaper?" for both engines.

    tiny     a few cases at 48x32, for the test suite (seconds)
    quick    `phongcl bench`: every model x viewer x kind at 512x512 with 1, 16, 64 lights, the
             pow and shininess sweeps at 512x512, 1080p, the peers (< 3 minutes on 2 cores)
    results  what bench/RESULTS.md records (~10 minutes on 2 cores): the model x viewer x kind x
             lights {1, 4, 16, 64, 256} sweep at 512x512 (default engine, and the readable "simple"
             kernel), every model x viewer x kind at 1080p with
             16 lights, resolutions up to 4K, pow x shininess at 1080p, ranged lights, peers at 1080p
    full     `phongcl bench --full`: model x viewer x kind x lights x resolution, for the default
             engine and the simple kernel (420 cases), then
             model x pow x shininess at 1080p, ranged lights 16..256 at 1080p, peers at 1080p
"""
from __future__ import annotations

from itertools import product

from .workload import LIGHT_KINDS, Case

SPECULARS = ("phong", "blinn")
VIEWERS = ("local", "infinite")
LIGHT_COUNTS = (1, 4, 16, 64, 256)
RESOLUTIONS = ((512, 512), (1920, 1080), (3840, 2160))
SHININESS = (8.0, 32.0, 128.0, 256.0)
POW_IMPLS = ("pow", "powr", "native_powr", "exp2", "squaring", "schlick")
PRESETS = ("tiny", "quick", "results", "full")
ENGINES = ("simple", "auto")
PEER_NAMES = ("numpy", "numba", "drjit")


def _unique(cases) -> list[Case]:
    seen, out = set(), []
    for c in cases:
        if c.id not in seen:
            seen.add(c.id)
            out.append(c)
    return out


def _models_viewers_kinds(lights, sizes, **fixed):
    return [Case(specular=s, viewer=v, kind=k, lights=n, width=w, height=h, **fixed)
            for (w, h), n, k, v, s in product(sizes, lights, LIGHT_KINDS, VIEWERS, SPECULARS)]


def _pow_shininess(size, pows, shininess, engine="simple"):
    """Point lights, 16 of them: the pow sweep runs on the readable kernel (engine "simple"), the only
    one with every pow implementation, so the implementations compare on the same kernel."""
    w, h = size
    return [Case(specular=s, kind="point", lights=16, width=w, height=h, shininess=ns, pow=p, engine=engine)
            for p, ns, s in product(pows, shininess, SPECULARS)]


def shading_cases(preset: str) -> list[Case]:
    """The OpenCL shading cases of a preset, in run order."""
    if preset == "tiny":
        return _unique(_models_viewers_kinds((1, 4), [(48, 32)])
                       + _pow_shininess((48, 32), POW_IMPLS, (32.0,)))
    if preset == "quick":
        return _unique(_models_viewers_kinds((1, 16, 64), [(512, 512)])
                       + [Case(specular=s, width=1920, height=1080) for s in SPECULARS]
                       + _pow_shininess((512, 512), POW_IMPLS, (32.0,))
                       + _pow_shininess((512, 512), ("exp2",), SHININESS))
    if preset == "results":
        return _unique(_models_viewers_kinds(LIGHT_COUNTS, [(512, 512)])
                       + _models_viewers_kinds(LIGHT_COUNTS, [(512, 512)], engine="simple")
                       + _models_viewers_kinds((16,), [(1920, 1080)])
                       + [Case(specular=s, width=w, height=h) for (w, h), s in product(RESOLUTIONS, SPECULARS)]
                       + _pow_shininess((1920, 1080), POW_IMPLS, (32.0,))
                       + _pow_shininess((1920, 1080), ("exp2", "squaring"), SHININESS)
                       + _pow_shininess((1920, 1080), ("exp2",), SHININESS, engine="auto")
                       + [Case(specular=s, lights=n, width=1920, height=1080, ranged=r)
                          for n, s, r in product((16, 256), SPECULARS, (True, False))])
    if preset == "full":
        return _unique(_models_viewers_kinds(LIGHT_COUNTS, RESOLUTIONS)
                       + _models_viewers_kinds(LIGHT_COUNTS, RESOLUTIONS, engine="simple")
                       + _pow_shininess((1920, 1080), POW_IMPLS, SHININESS)
                       + _pow_shininess((1920, 1080), ("exp2",), SHININESS, engine="auto")
                       + [Case(specular=s, lights=n, width=1920, height=1080, ranged=True)
                          for n, s in product((16, 64, 256), SPECULARS)])
    raise ValueError(f"unknown preset {preset!r}: expected one of {', '.join(PRESETS)}")


def pair_cases(preset: str) -> list[Case]:
    """Cases run as R/H pairs in alternating rounds (measure.paired_case): the answer table, for
    the readable kernel (engine "simple") and for what users get by default (engine "auto": the
    fast path, which supports every light kind these cases use)."""
    if preset == "tiny":
        sizes, lights = [(48, 32)], (4,)
    elif preset == "quick":
        sizes, lights = [(512, 512)], (16,)
    elif preset == "results":
        return _pairs([(1920, 1080)], (16,)) + _pairs([(512, 512)], (64,))
    else:
        sizes, lights = [(1920, 1080)], (16, 256)
    return _pairs(sizes, lights)


def _pairs(sizes, lights) -> list[Case]:
    return [Case(specular="blinn", viewer=v, kind=k, lights=n, width=w, height=h, engine=e)
            for (w, h), n, e, k, v in product(sizes, lights, ENGINES, LIGHT_KINDS, VIEWERS)]


def peer_cases(preset: str) -> list[tuple[str, Case]]:
    """(peer, case) pairs: the headline case (16 point lights, local viewer), R and H."""
    size = {"tiny": (48, 32), "quick": (512, 512)}.get(preset, (1920, 1080))
    return [(p, Case(specular=s, width=size[0], height=size[1])) for p, s in product(PEER_NAMES, SPECULARS)]


def colour_size(preset: str) -> tuple[int, int]:
    return {"tiny": (48, 32)}.get(preset, (1920, 1080))


def colour_image_bytes(preset: str) -> int:
    """Bytes of one colour case's float32 RGB image (what the same-bytes copy kernels copy)."""
    w, h = colour_size(preset)
    return w * h * 3 * 4


# The cases that decide a target (speed targets, colour against copy and against OpenCV) run this
# many times the suite's rounds: on a shared machine only some rounds are quiet, and these cases
# are cheap (report.targets_md's quiet-round share needs enough of them).
TARGET_ROUNDS_FACTOR = 3


def limit_scale(preset: str) -> float:
    """Work of the limit kernels relative to the default (tiny runs them small)."""
    return 1.0 / 64 if preset == "tiny" else 1.0


def many_lights_case(preset: str, specular: str = "blinn") -> Case:
    """The case of the culling, memory and end-to-end figures: ranged point lights (256; 32 in tiny)."""
    w, h = {"tiny": (48, 32), "quick": (512, 512)}.get(preset, (1920, 1080))
    return Case(specular=specular, width=w, height=h, lights=32 if preset == "tiny" else 256, ranged=True)


def goniometric_case(preset: str, specular: str = "blinn") -> Case:
    """The goniometric lights' case: 16 of them (workload.goniometric_distribution), unbounded, at the
    headline case's size."""
    w, h = {"tiny": (48, 32), "quick": (512, 512)}.get(preset, (1920, 1080))
    return Case(specular=specular, kind="goniometric", width=w, height=h, lights=16)


def memory_sizes(preset: str) -> list[tuple[int, int]]:
    """Image sizes whose peak resident memory is measured (one process each)."""
    return {"tiny": [(48, 32)], "quick": [(1920, 1080)]}.get(preset, [(1920, 1080), (3840, 2160), (7680, 4320)])


def output_sizes(preset: str) -> list[tuple[int, int]]:
    """Image sizes of the output case (the headline lights, a new image per call against the same
    array given again through `out=`): where the image outgrows the cache, its fresh pages cost."""
    return {"tiny": [(48, 32)], "quick": [(1920, 1080)]}.get(preset, [(1920, 1080), (3840, 2160)])


def e2e_engines(preset: str) -> tuple[str, ...]:
    """Engines whose `phongcl shade` end-to-end split is measured (the readable one takes ~8 s per
    1080p run of the many-lights case, so only in the results and full presets)."""
    return ("fast", "simple") if preset in ("results", "full") else ("fast",)

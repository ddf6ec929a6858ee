"""phongcl: deferred Phong / Blinn-Phong shading of G-buffers on OpenCL devices.

    scene = phongcl.load_scene("scenes/spheres.toml")
    rgba = phongcl.shade(scene)              # (H, W, 4) float32, linear, on the default device
    ref = phongcl.reference.shade(scene)     # the same in plain NumPy

The names below are loaded on first use (PEP 562): `import phongcl` itself imports nothing heavy, so
the `phongcl` command (phongcl.console) can answer Ctrl-C while NumPy, OpenImageIO and pyopencl load.
"""
import importlib
import importlib.util

from . import environment  # noqa: F401  (PoCL's defaults, before any device query starts it)

__version__ = "0.1.0"

#: public name -> the module that defines it (a module's own name: the submodule itself)
_EXPORTS = {
    "GBuffer": "gbuffer", "GBufferError": "gbuffer", "load_gbuffer": "gbuffer", "procedural": "gbuffer",
    "read_gbuffer": "gbuffer",
    "DeviceError": "runtime", "KernelBuildError": "runtime", "get_runtime": "runtime", "list_devices": "runtime",
    "select_device": "runtime",
    "Scene": "scene", "SceneError": "scene", "load_scene": "scene", "parse_scene": "scene",
    "ShadeStats": "shading", "shade": "shading",
    "colour": "colour", "fast": "fast", "reference": "reference", "shade_file": "shade_file",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        # any other submodule, as the eager package had them: phongcl.gbuffer, phongcl.scene, ...
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            module = name
        else:
            raise AttributeError(f"module 'phongcl' has no attribute {name!r}")
    loaded = importlib.import_module(f".{module}", __name__)
    value = loaded if module == name else getattr(loaded, name)
    globals()[name] = value                  # once: later lookups are plain attribute reads
    return value


def __dir__() -> list:
    return sorted(set(globals()) | set(_EXPORTS))

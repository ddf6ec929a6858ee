"""phongcl: deferred Phong / Blinn-Phong shading of G-buffers on OpenCL devices.

    scene = phongcl.load_scene("scenes/spheres.toml")
    rgba = phongcl.shade(scene)              # (H, W, 4) float32, linear, on the default device
    ref = phongcl.reference.shade(scene)     # the same in plain NumPy
"""
from . import colour, fast, reference, shade_file
from .gbuffer import GBuffer, GBufferError, load_gbuffer, procedural, read_gbuffer
from .runtime import DeviceError, KernelBuildError, get_runtime, list_devices, select_device
from .scene import Scene, SceneError, load_scene, parse_scene
from .shading import ShadeStats, shade

__version__ = "0.1.0"
__all__ = ["GBuffer", "GBufferError", "DeviceError", "KernelBuildError", "Scene", "SceneError", "ShadeStats",
           "get_runtime", "list_devices", "load_gbuffer", "load_scene", "parse_scene", "procedural",
           "read_gbuffer", "reference", "colour", "fast", "select_device", "shade", "shade_file"]

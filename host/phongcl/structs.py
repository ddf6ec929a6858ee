"""numpy mirrors of the C structs in kernels/phong_types.h (tests/test_structs.py checks them on the device),
and the kernel headers' constants the host needs."""
import numpy as np

# Light kinds and fog modes: the same numbers as the #defines in phong_types.h.
LIGHT_KINDS = ("directional", "point", "spot", "warn", "goniometric")
N_LIGHT_KIND_SLOTS = 8  # length of ShadeParams.n_lights
FOG_MODES = ("none", "exp", "exp2", "linear")

_F4 = (np.float32, 4)

light_dtype = np.dtype([
    ("position", _F4),      # xyz position, w range
    ("direction", _F4),     # unit travel direction / axis
    ("color", _F4),         # I_l = colour * intensity
    ("attenuation", _F4),   # a0, a1, a2
    ("halfway", _F4),       # constant H (directional light, infinite viewer)
    ("frame_x", _F4),       # Warn frame x
    ("frame_y", _F4),       # Warn frame y
    ("flap_min", _F4),      # Warn flap box, light frame
    ("flap_max", _F4),
    ("cone", _F4),          # cos(cutoff), cos(cutoff - softness), exponent, flap softness
    ("table_offset", np.int32),        # goniometric: first float of its table in the tables buffer
    ("table_n_vertical", np.int32),
    ("table_n_horizontal", np.int32),
    ("pad_table", np.int32),
], align=True)

material_dtype = np.dtype([
    ("ambient", _F4),
    ("diffuse", _F4),
    ("specular", _F4),
    ("emission", _F4),
    ("shininess", np.float32),
    ("pad", np.float32, 3),
], align=True)

shade_params_dtype = np.dtype([
    ("eye", _F4),
    ("view_dir", _F4),
    ("forward", _F4),
    ("ambient", _F4),
    ("background", _F4),
    ("fog_color", _F4),
    ("fog", _F4),           # density, start, end
    ("output_encode", _F4),  # colour_output.h's constants (colour.output_constants)
    ("output_toe", _F4),
    ("n_lights", np.int32, N_LIGHT_KIND_SLOTS),
    ("n_materials", np.int32),
    ("fog_mode", np.int32),
    ("fog_planar", np.int32),
    ("pad3", np.int32),
], align=True)

# Constants of the fast kernels' headers (tests/test_structs.py reads them there).
FAST_PACK = 16           # pixels of one row per pack: kernels/pack16.h's FAST_PACK
FAST_TILE = 16           # culling tile edge in pixels: kernels/shade_fast.h's FAST_TILE (pack_bounds writes
                         # one box per pack where fast.shade sizes one per tile row: the two must agree)
FAST_POW_INT_MAX = 256   # integer exponents up to it are raised by squaring: kernels/fast_math.h's
#: build options of the fast shading and colour kernels (denormals as 0, as their error bounds assume)
FAST_BUILD_OPTIONS = ("-cl-denorms-are-zero", "-cl-mad-enable")

# Sizes the C compiler must agree with (float4 members first, so no hidden padding).
STRUCTS = {"Light": light_dtype, "Material": material_dtype, "ShadeParams": shade_params_dtype}

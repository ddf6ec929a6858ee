"""The numpy dtypes in phongcl.structs mirror the C structs of kernels/phong_types.h.

A probe kernel, generated from the dtypes, copies every field of a host-filled struct into a flat
array: a field name missing in C fails to compile, a wrong offset reads the wrong value, and
sizeof() is compared with the dtype's itemsize.
"""
import numpy as np
import pyopencl as cl
import pytest

from phongcl import structs
from phongcl.runtime import load_source


def _field_reads(dtype):
    """C expressions reading each 4-byte slot of each field of `s`, in dtype order."""
    reads = []
    for name in dtype.names:
        sub, _ = dtype.fields[name]
        base = sub.base if sub.shape else sub
        count = int(np.prod(sub.shape)) if sub.shape else 1
        if sub.shape == (4,) and base == np.float32:
            reads += [f"(float)s->{name}.s{k}" for k in range(4)]      # float4 member
        elif sub.shape:
            reads += [f"(float)s->{name}[{k}]" for k in range(count)]  # C array member
        else:
            reads.append(f"(float)s->{name}")
    return reads


def _expected(dtype):
    """A struct with slot k holding k + 1 (as float or int), and the flat values the probe must return."""
    rec = np.zeros(1, dtype)
    flat = []
    for name in dtype.names:
        sub, _ = dtype.fields[name]
        count = int(np.prod(sub.shape)) if sub.shape else 1
        values = np.arange(len(flat) + 1, len(flat) + 1 + count)
        rec[name] = values.reshape(sub.shape) if sub.shape else values[0]
        flat += list(values)
    return rec, np.array(flat, np.float32)


@pytest.mark.parametrize("struct_name", sorted(structs.STRUCTS))
def test_struct_matches_header(device, struct_name):
    dtype = structs.STRUCTS[struct_name]
    reads = _field_reads(dtype)
    body = "\n".join(f"    out[{k}] = {expr};" for k, expr in enumerate(reads))
    source = (load_source("phong_types.h") +
              f"\n__kernel void probe(__global const {struct_name} *s, __global float *out, __global uint *size)\n"
              f"{{\n{body}\n    size[0] = (uint)sizeof({struct_name});\n}}\n")
    prog = cl.Program(device.context, source).build()
    rec, expected = _expected(dtype)
    out = np.zeros(len(reads), np.float32)
    size = np.zeros(1, np.uint32)
    mf = cl.mem_flags
    s_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=rec)
    o_buf = cl.Buffer(device.context, mf.WRITE_ONLY, out.nbytes)
    z_buf = cl.Buffer(device.context, mf.WRITE_ONLY, 4)
    prog.probe(device.queue, (1,), None, s_buf, o_buf, z_buf)
    cl.enqueue_copy(device.queue, out, o_buf)
    cl.enqueue_copy(device.queue, size, z_buf)
    device.queue.finish()
    assert size[0] == dtype.itemsize, f"sizeof({struct_name}) = {size[0]} in C, {dtype.itemsize} in numpy"
    np.testing.assert_array_equal(out, expected)


def test_light_kinds_match_header():
    header = load_source("phong_types.h")
    for k, kind in enumerate(structs.LIGHT_KINDS):
        assert f"#define LIGHT_{kind.upper()}" in header
        line = next(l for l in header.splitlines() if l.startswith(f"#define LIGHT_{kind.upper()}"))
        assert int(line.split()[2]) == k
    for k, mode in enumerate(structs.FOG_MODES):
        line = next(l for l in header.splitlines() if l.startswith(f"#define FOG_{mode.upper()}"))
        assert int(line.split()[2]) == k

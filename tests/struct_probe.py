"""Check a numpy dtype against the C struct of the same name, on the device.

A probe kernel, generated from the dtype, copies every field of a host-filled struct into a flat
array: a field name missing in C fails to compile, a wrong offset reads the wrong value, and
sizeof() is compared with the dtype's itemsize. A numpy (4,) float32 field is a float4 in C;
other array fields are C arrays.
"""
import numpy as np
import pyopencl as cl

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


def check_struct(device, header: str, struct_name: str, dtype) -> None:
    """Assert that `dtype` mirrors `struct_name` of kernels/`header` (fields, offsets, size)."""
    reads = _field_reads(dtype)
    body = "\n".join(f"    out[{k}] = {expr};" for k, expr in enumerate(reads))
    source = (load_source(header) +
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
    cl.Kernel(prog, "probe")(device.queue, (1,), None, s_buf, o_buf, z_buf)
    cl.enqueue_copy(device.queue, out, o_buf)
    cl.enqueue_copy(device.queue, size, z_buf)
    device.queue.finish()
    assert size[0] == dtype.itemsize, f"sizeof({struct_name}) = {size[0]} in C, {dtype.itemsize} in numpy"
    np.testing.assert_array_equal(out, expected)

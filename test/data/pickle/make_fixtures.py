#!/usr/bin/env python3
"""Writes the pickle fixtures for test/data/test_pickle_reader.cpp (python3 stdlib only).

numpy is not needed: numpy pickles an array through the ordinary pickle machinery, with
ndarray.__reduce__ returning
    (numpy.core.multiarray._reconstruct, (numpy.ndarray, (0,), b'b'),
     (1, shape, dtype, is_fortran, raw_bytes))
and dtype.__reduce__ returning
    (numpy.dtype, ('f8', False, True), (3, '<', None, None, None, -1, -1, 0)).
So this script registers stand-in modules named numpy / numpy.core.multiarray whose classes
return exactly those tuples, and lets the standard Pickler write the opcode stream; the result
has the same opcodes and memo layout as a real numpy file (compare with
`python3 -m pickletools FILE`). The stand-ins live only inside this process.

Every fixture that should load is read back here with pickle.loads (through the stand-ins) and
compared with its source, so a broken fixture fails at generation time, not in the C++ test.

Run from anywhere: python3 test/data/pickle/make_fixtures.py
"""
import collections
import os
import pickle
import struct
import sys
import types

OUT = os.path.dirname(os.path.abspath(__file__))


# ---- Stand-ins for the numpy names that appear in array pickles -----------------------------

def _make_module(name):
    module = types.ModuleType(name)
    sys.modules[name] = module
    return module


np = _make_module("numpy")
np_core = _make_module("numpy.core")
np_core_ma = _make_module("numpy.core.multiarray")
np2_core = _make_module("numpy._core")
np2_core_ma = _make_module("numpy._core.multiarray")


class dtype:  # noqa: N801 (numpy's name)
    _cache = {}

    def __init__(self, code, align=False, copy=True):
        self.code = code
        self.order = None

    def __setstate__(self, state):
        self.order = state[1]
        self.state = state

    def __reduce__(self):
        return (dtype, (self.code, False, True), (3, self.order, None, None, None, -1, -1, 0))

    @classmethod
    def get(cls, code, order):
        # numpy's builtin dtypes are singletons, so a file memoizes and reuses each one.
        key = (code, order)
        if key not in cls._cache:
            d = cls(code)
            d.order = order
            cls._cache[key] = d
        return cls._cache[key]


class ndarray:  # noqa: N801
    def __init__(self, shape=(), code="f8", order="<", raw=b"", fortran=False, numpy2=False):
        self.shape, self.raw, self.fortran, self.numpy2 = tuple(shape), raw, fortran, numpy2
        self.dtype = dtype.get(code, order) if code else None

    def __setstate__(self, state):
        _, self.shape, self.dtype, self.fortran, self.raw = state

    def __reduce__(self):
        rebuild = _reconstruct2 if self.numpy2 else _reconstruct
        # tuple([0]) is a fresh object each time, like numpy's (0,), so it is not memoized.
        return (rebuild, (ndarray, tuple([0]), b"b"),
                (1, self.shape, self.dtype, self.fortran, self.raw))

    def key(self):
        return (self.shape, self.dtype.code, self.dtype.order, self.fortran, self.raw)


class Scalar:
    """A numpy scalar such as numpy.float64(2.5): scalar(dtype, raw element bytes)."""

    def __init__(self, code, raw, numpy2=False):
        self.dtype, self.raw, self.numpy2 = dtype.get(code, "<"), raw, numpy2

    def __reduce__(self):
        return (_scalar2 if self.numpy2 else _scalar, (self.dtype, self.raw))

    def key(self):
        return ("scalar", self.dtype.code, self.raw)


def _reconstruct(cls, shape, typecode):
    return ndarray.__new__(ndarray)


def _reconstruct2(cls, shape, typecode):
    return ndarray.__new__(ndarray)


def _scalar(d, raw):
    s = Scalar.__new__(Scalar)
    s.dtype, s.raw = d, raw
    return s


def _scalar2(d, raw):
    return _scalar(d, raw)


# Give each stand-in the module and name that numpy 1 / numpy 2 record in a pickle.
for fn, module, name in [(_reconstruct, np_core_ma, "_reconstruct"),
                         (_reconstruct2, np2_core_ma, "_reconstruct"),
                         (_scalar, np_core_ma, "scalar"),
                         (_scalar2, np2_core_ma, "scalar")]:
    fn.__module__, fn.__qualname__ = module.__name__, name
    setattr(module, name, fn)
for cls in (dtype, ndarray):
    cls.__module__ = "numpy"
    setattr(np, cls.__name__, cls)


# ---- Data --------------------------------------------------------------------------------

def f64(*values):
    return struct.pack("<%dd" % len(values), *values)


def f32(*values):
    return struct.pack("<%df" % len(values), *values)


def i64(*values):
    return struct.pack("<%dq" % len(values), *values)


def i32(*values):
    return struct.pack("<%di" % len(values), *values)


_shared = [1, 2]
CONTAINERS = {
    "none": None, "true": True, "false": False,
    "small": 7, "int2": 300, "neg": -3, "int4": -70000,
    "big": 2 ** 40, "neg_big": -(2 ** 40) - 5, "max": 2 ** 63 - 1, "min": -(2 ** 63),
    "float": 1.5, "neg_float": -0.1,
    "str": "h\u00e9llo", "empty_str": "", "long_str": "x" * 256,
    "list": [1, "two", 3.0, [4]],
    "tuple1": (1,), "tuple2": (1, 2), "tuple3": ("a", None, False), "tuple5": (1, 2, 3, 4, 5),
    "empty_tuple": (), "empty_list": [], "nested": {"a": {"b": []}},
    "int_keys": {5: "five", -1: "minus one"},
    "shared": [_shared, _shared],
}


def arrays(numpy2=False):
    return {
        # values in C order; f64_fortran stores [[1, 2, 3], [4, 5, 6]] column by column
        "f32": ndarray((2, 3), "f4", "<", f32(0.5, -1.25, 2.0, 3.5, 4.0, -8.0), numpy2=numpy2),
        "i64": ndarray((4,), "i8", "<", i64(-1, 0, 2 ** 40, -(2 ** 62)), numpy2=numpy2),
        "i32": ndarray((3,), "i4", "<", i32(7, -7, 2 ** 31 - 1), numpy2=numpy2),
        "f64": ndarray((2, 3), "f8", "<", f64(1, 2, 3, 4, 5, 6), numpy2=numpy2),
        "f64_fortran": ndarray((2, 3), "f8", "<", f64(1, 4, 2, 5, 3, 6), fortran=True,
                               numpy2=numpy2),
        "b1": ndarray((3,), "b1", "|", b"\x01\x00\x01", numpy2=numpy2),
        "u1": ndarray((2, 2), "u1", "|", b"\x00\x7f\x80\xff", numpy2=numpy2),
        "empty": ndarray((0, 3), "f8", "<", b"", numpy2=numpy2),
        "scalar": Scalar("f8", f64(2.5), numpy2=numpy2),
        "int_scalar": Scalar("i8", i64(-42), numpy2=numpy2),
    }


def canon(obj):
    """Comparable form of a fixture object tree (stand-in arrays become tuples)."""
    if isinstance(obj, dict):
        return {k: canon(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(canon(v) for v in obj)
    if isinstance(obj, (ndarray, Scalar)):
        return obj.key()
    return obj


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)
    return data


def write_checked(name, obj, protocol):
    data = write(name, pickle.dumps(obj, protocol=protocol))
    assert canon(pickle.loads(data)) == canon(obj), name
    return data


# ---- Fixtures that must load ---------------------------------------------------------------

write_checked("containers_p2.pkl", CONTAINERS, 2)
with_bytes = dict(CONTAINERS, bytes=b"\x00\x01\xff")
write_checked("containers_p3.pkl", with_bytes, 3)
write_checked("containers_p4.pkl", with_bytes, 4)
arrays_p4 = write_checked("arrays_p4.pkl", arrays(), 4)
write_checked("arrays_p3.pkl", arrays(), 3)
write_checked("numpy2_p4.pkl", {"x": arrays(numpy2=True)["f64"],
                                "scalar": arrays(numpy2=True)["int_scalar"]}, 4)

# Python 2 + numpy 1 style: GLOBAL, BINPUT, SHORT_BINSTRING for every str (and for the raw
# array bytes), ints for dtype's align/copy flags. Written by hand since Python 3 cannot.
P = pickle
py2 = b"".join([
    P.PROTO, b"\x02", P.EMPTY_DICT, P.BINPUT, b"\x00",
    P.SHORT_BINSTRING, b"\x01", b"a", P.BINPUT, b"\x01",
    P.GLOBAL, b"numpy.core.multiarray\n_reconstruct\n", P.BINPUT, b"\x02",
    P.GLOBAL, b"numpy\nndarray\n", P.BINPUT, b"\x03",
    P.BININT1, b"\x00", P.TUPLE1, P.SHORT_BINSTRING, b"\x01", b"b", P.BINPUT, b"\x04",
    P.TUPLE3, P.REDUCE, P.BINPUT, b"\x05",
    P.MARK, P.BININT1, b"\x01", P.BININT1, b"\x02", P.TUPLE1,
    P.GLOBAL, b"numpy\ndtype\n", P.BINPUT, b"\x06",
    P.SHORT_BINSTRING, b"\x02", b"f8", P.BININT1, b"\x00", P.BININT1, b"\x01", P.TUPLE3,
    P.REDUCE, P.BINPUT, b"\x07",
    P.MARK, P.BININT1, b"\x03", P.SHORT_BINSTRING, b"\x01", b"<", P.NONE, P.NONE, P.NONE,
    P.BININT, b"\xff\xff\xff\xff", P.BININT, b"\xff\xff\xff\xff", P.BININT1, b"\x00",
    P.TUPLE, P.BUILD, P.NEWFALSE, P.SHORT_BINSTRING, b"\x10", f64(0.25, -4.0),
    P.TUPLE, P.BUILD, P.SETITEM, P.STOP,
])
write("py2_p2.pkl", py2)
got = pickle.loads(py2, encoding="latin1")
assert got["a"].shape == (2,) and got["a"].raw.encode("latin1") == f64(0.25, -4.0)

# ---- Fixtures that must be refused -----------------------------------------------------------

# The classic exploit: os.system('echo pwned'), once with GLOBAL (protocol 2) and once with
# STACK_GLOBAL (protocol 4). pickle.dumps would record 'posix', so these are spelled by hand.
write("forbidden_global.pkl", P.PROTO + b"\x02" + P.GLOBAL + b"os\nsystem\n" +
      P.BINUNICODE + struct.pack("<I", 10) + b"echo pwned" + P.TUPLE1 + P.REDUCE + P.STOP)
write("forbidden_stack_global.pkl", P.PROTO + b"\x04" + P.SHORT_BINUNICODE + b"\x02os" +
      P.MEMOIZE + P.SHORT_BINUNICODE + b"\x06system" + P.MEMOIZE + P.STACK_GLOBAL +
      P.MEMOIZE + P.SHORT_BINUNICODE + b"\x0aecho pwned" + P.MEMOIZE + P.TUPLE1 + P.REDUCE +
      P.STOP)
write("ordered_dict.pkl", pickle.dumps(collections.OrderedDict(a=1), protocol=4))
# Python 3 pickles bytes at protocol 2 through _codecs.encode, which is not whitelisted.
write("bytes_p2.pkl", pickle.dumps({"raw": b"ab"}, protocol=2))
write("big_endian.pkl", pickle.dumps({"x": ndarray((2,), "f8", ">", f64(1, 2)[::-1])}, 4))
write("bad_length.pkl", pickle.dumps({"x": ndarray((2, 3), "f8", "<", f64(1, 2, 3, 4, 5))}, 4))
obj_array = ndarray((2,), "O8", "|", None)
obj_array.raw = ["a", "b"]  # object arrays pickle their elements as a list
write("object_array.pkl", pickle.dumps({"x": obj_array}, 4))
# arrays_p4.pkl cut inside the data of its first array.
cut = arrays_p4.index(f32(0.5)) + 5
write("truncated.pkl", arrays_p4[:cut])

total = sum(os.path.getsize(os.path.join(OUT, n)) for n in os.listdir(OUT) if n.endswith(".pkl"))
print("wrote fixtures to %s (%d bytes of .pkl)" % (OUT, total))

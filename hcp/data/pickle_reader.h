// A restricted reader for Python pickles that hold numpy arrays (the D3IL demonstration files).
//
// Why not embed Python: pickle is a small stack machine whose GLOBAL/REDUCE opcodes call any
// importable Python function, so loading an untrusted pickle with Python runs arbitrary code.
// This reader interprets the opcode stream itself and knows only plain containers plus the few
// numpy callables that rebuild an ndarray; it never executes anything from the file. Every other
// global or opcode, and every malformed or truncated stream, is refused with a one-line
// hcp::Error naming the source, the byte offset and the problem.
//
// Supported input: pickle protocols 0-5 restricted to the opcodes below (numpy writes protocol 2-4
// this way; protocol 5 is accepted, but numpy's protocol-5 array form uses
// numpy.core.numeric._frombuffer, which is not allowed).
//   framing/control: PROTO FRAME STOP MARK POP POP_MARK DUP
//   memo:            PUT BINPUT LONG_BINPUT GET BINGET LONG_BINGET MEMOIZE
//   scalars:         NONE NEWTRUE NEWFALSE INT BININT BININT1 BININT2 LONG1 LONG4 BINFLOAT
//   text/bytes:      BINUNICODE SHORT_BINUNICODE BINUNICODE8 BINSTRING SHORT_BINSTRING
//                    BINBYTES SHORT_BINBYTES BINBYTES8
//   containers:      EMPTY_DICT EMPTY_LIST EMPTY_TUPLE TUPLE TUPLE1 TUPLE2 TUPLE3 APPEND APPENDS
//                    SETITEM SETITEMS DICT LIST
//   numpy only:      GLOBAL STACK_GLOBAL REDUCE BUILD, for exactly these globals:
//                    numpy.core.multiarray._reconstruct, numpy._core.multiarray._reconstruct,
//                    numpy.ndarray, numpy.dtype,
//                    numpy.core.multiarray.scalar, numpy._core.multiarray.scalar
// Semantics follow Python: containers are shared by reference while the stream is read (memo,
// DUP, BUILD act on the shared object); the result is then copied into a plain Value tree.
// A structure that contains itself, nests deeper than 1000 levels, or expands through shared
// references far beyond the input size is refused.
#pragma once

#include <string>

#include "hcp/data/pickle_value.h"

namespace hcp::pickle {

/// Reads and decodes a whole pickle file; errors name `path`.
Value read_pickle_file(const std::string& path);

/// Decodes a pickle held in memory; errors name `source_name` (e.g. the file it came from).
Value read_pickle_bytes(const std::string& bytes, const std::string& source_name);

}  // namespace hcp::pickle

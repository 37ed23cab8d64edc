// Reading and writing NumPy .npy files: the format the Python tools exchange arrays in.
// Versions 1.0, 2.0 and 3.0 are readable; 1.0 is written (2.0 when the header needs more than
// 65535 bytes). Only C order and little-endian data are supported.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace aerobatch {

enum class NpyDtype { kUint8, kBool, kFloat32, kFloat64, kInt32, kInt64, kUint32 };

// The NumPy name of the dtype: "uint8", "bool", "float32", "float64", "int32", "int64", "uint32".
const char* npy_dtype_name(NpyDtype dtype);
// Bytes per element: 1, 1, 4, 8, 4, 8, 4.
size_t npy_dtype_size(NpyDtype dtype);

struct NpyArray {
  NpyDtype dtype = NpyDtype::kUint8;
  std::vector<int64_t> shape;
  std::vector<unsigned char> data;  // raw bytes, C order, little-endian

  // The product of `shape` (1 for a 0-D array). Throws std::invalid_argument for a negative
  // dimension or a product that overflows int64_t.
  int64_t element_count() const;
};

// Reads a whole .npy file. `field` is the CLI flag name used in error messages ("--occupancy").
// Every failure throws InputError(field, quoted(path) + " (details)", allowed) with a one-line
// text: unreadable or missing file, bad magic, unsupported version, malformed header dict,
// fortran_order True, unsupported descr (big-endian, object, ...), a negative dimension or a size
// that overflows, and data shorter or longer than the shape implies.
NpyArray read_npy(const std::string& path, const std::string& field);

// Writes `bytes` (element_count * npy_dtype_size bytes; may be null when that is 0) with the given
// dtype and shape to exactly `path`; the caller chooses temporary names (see AtomicFileSet).
// The header is byte-for-byte what numpy.save writes. Throws std::runtime_error naming the path
// on I/O failure, std::invalid_argument for a negative or overflowing shape.
void write_npy(const std::string& path, NpyDtype dtype, const std::vector<int64_t>& shape,
               const void* bytes);

// The header write_npy writes for this dtype and shape (the data follows it): for writing a
// tensor in pieces. Throws std::invalid_argument for a negative or overflowing shape.
std::string npy_header(NpyDtype dtype, const std::vector<int64_t>& shape);

}  // namespace aerobatch

#include "host/npy.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>
#include <system_error>

#include "host/error.h"

namespace aerobatch {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
constexpr size_t kArrayAlign = 64;              // numpy aligns the data start for mmap
constexpr size_t kGrowthAxisMaxDigits = 21;     // numpy leaves room to grow shape[0] in place
constexpr size_t kMaxHeaderBytes = 1 << 20;     // refuse absurd headers instead of allocating them
constexpr size_t kUnknownSizeChunk = 64 << 20;  // read step when the file size is unknown (pipes)

constexpr char kAllowedFile[] = "a readable .npy file";
constexpr char kAllowedMagic[] = "a .npy file (starting with \\x93NUMPY)";
constexpr char kAllowedVersion[] = "a .npy file of format version 1.0, 2.0 or 3.0";
constexpr char kAllowedHeader[] =
    "a .npy header dict like {'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
constexpr char kAllowedOrder[] = "fortran_order False (C order; use np.ascontiguousarray)";
constexpr char kAllowedDescr[] =
    "descr '|u1', '|b1', '<f4', '<f8', '<i4', '<i8' or '<u4' (little-endian)";
constexpr char kAllowedShape[] = "non-negative dimensions whose size in bytes fits in 64 bits";

struct DtypeInfo {
  NpyDtype dtype;
  const char* name;
  const char* code;  // descr without the byte-order character
  size_t size;
  char write_order;  // byte-order character numpy writes
};

constexpr DtypeInfo kDtypes[] = {
    {NpyDtype::kUint8, "uint8", "u1", 1, '|'},     {NpyDtype::kBool, "bool", "b1", 1, '|'},
    {NpyDtype::kFloat32, "float32", "f4", 4, '<'}, {NpyDtype::kFloat64, "float64", "f8", 8, '<'},
    {NpyDtype::kInt32, "int32", "i4", 4, '<'},     {NpyDtype::kInt64, "int64", "i8", 8, '<'},
    {NpyDtype::kUint32, "uint32", "u4", 4, '<'},
};

const DtypeInfo& dtype_info(NpyDtype dtype) {
  for (const DtypeInfo& info : kDtypes) {
    if (info.dtype == dtype) return info;
  }
  throw std::invalid_argument("unknown NpyDtype " + std::to_string(static_cast<int>(dtype)));
}

// Multiplies non-negative values; false on int64_t overflow.
bool checked_mul(int64_t a, int64_t b, int64_t* out) {
  if (a != 0 && b > std::numeric_limits<int64_t>::max() / a) return false;
  *out = a * b;
  return true;
}

// Byte size of an array, or false when a dimension is negative or the size overflows. Zero
// dimensions are skipped in the product so that (0, 2^62, 2^62) is refused like numpy does.
bool array_bytes(const std::vector<int64_t>& shape, size_t item_size, int64_t* bytes) {
  int64_t product = static_cast<int64_t>(item_size);
  bool empty = false;
  for (int64_t dim : shape) {
    if (dim < 0) return false;
    if (dim == 0) {
      empty = true;
    } else if (!checked_mul(product, dim, &product)) {
      return false;
    }
  }
  if (static_cast<uint64_t>(product) > std::numeric_limits<size_t>::max()) return false;
  *bytes = empty ? 0 : product;
  return true;
}

// Python's repr of a shape tuple: "()", "(5,)", "(2, 3)".
std::string shape_repr(const std::vector<int64_t>& shape) {
  std::string text = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) text += ", ";
    text += std::to_string(shape[i]);
  }
  if (shape.size() == 1) text += ",";
  return text + ")";
}

// Makes untrusted header text safe for a one-line message: no control bytes, bounded length.
std::string printable(const std::string& text, size_t max_size = 40) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < max_size; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > max_size) out += "...";
  return out;
}

// A problem with the header text; read_npy turns it into an InputError.
struct HeaderProblem {
  std::string detail;
  const char* allowed;
};

struct HeaderFields {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

// A hand-written parser for the Python literal numpy writes as the header: a dict with the keys
// 'descr' (a string), 'fortran_order' (True/False) and 'shape' (a tuple of ints), in any order and
// with any whitespace. It only ever looks at text_[pos_] after checking pos_ < size.
class HeaderParser {
 public:
  explicit HeaderParser(const std::string& text) : text_(text) {}

  HeaderFields parse() {
    HeaderFields fields;
    bool seen_descr = false, seen_order = false, seen_shape = false;
    skip_space();
    expect('{');
    skip_space();
    while (!at('}')) {
      const std::string key = parse_string("a key");
      skip_space();
      expect(':');
      skip_space();
      if (key == "descr") {
        mark_seen(&seen_descr, key);
        if (at('[')) throw HeaderProblem{"structured dtypes are not supported", kAllowedDescr};
        fields.descr = parse_string("the descr string");
      } else if (key == "fortran_order") {
        mark_seen(&seen_order, key);
        fields.fortran_order = parse_bool();
      } else if (key == "shape") {
        mark_seen(&seen_shape, key);
        fields.shape = parse_shape();
      } else {
        fail("unexpected key '" + printable(key) + "'");
      }
      skip_space();
      if (!at('}')) {
        expect(',');
        skip_space();
      }
    }
    ++pos_;  // the '}'
    skip_space();
    if (pos_ != text_.size()) fail("unexpected text after the dict");
    if (!seen_descr || !seen_order || !seen_shape) {
      fail("the dict needs the keys 'descr', 'fortran_order' and 'shape'");
    }
    return fields;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw HeaderProblem{"malformed header: " + what + " at byte " + std::to_string(pos_),
                        kAllowedHeader};
  }

  bool at(char c) const { return pos_ < text_.size() && text_[pos_] == c; }

  void skip_space() {
    while (pos_ < text_.size() && std::strchr(" \t\n\r\f\v", text_[pos_]) != nullptr &&
           text_[pos_] != '\0') {
      ++pos_;
    }
  }

  void expect(char c) {
    if (!at(c)) fail(std::string("expected '") + c + "'");
    ++pos_;
  }

  void mark_seen(bool* seen, const std::string& key) {
    if (*seen) fail("key '" + key + "' repeated");
    *seen = true;
  }

  // A Python string literal without escapes (numpy never writes any in these keys).
  std::string parse_string(const char* what) {
    if (!at('\'') && !at('"')) fail(std::string("expected ") + what);
    const char quote = text_[pos_++];
    const size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\') fail("escape sequences are not supported");
      if (text_[pos_] == '\n') break;  // Python strings end on their line
      ++pos_;
    }
    if (pos_ == text_.size() || text_[pos_] != quote) fail("unterminated string");
    return text_.substr(start, pos_++ - start);
  }

  bool parse_word(const char* word) {
    const size_t size = std::strlen(word);
    if (text_.compare(pos_, size, word) != 0) return false;
    // "Truex" is a different identifier, not True followed by garbage.
    const size_t end = pos_ + size;
    if (end < text_.size() &&
        (std::isalnum(static_cast<unsigned char>(text_[end])) || text_[end] == '_')) {
      return false;
    }
    pos_ = end;
    return true;
  }

  bool parse_bool() {
    if (parse_word("True")) return true;
    if (parse_word("False")) return false;
    fail("fortran_order must be True or False");
  }

  // An integer with an optional sign and the 'L' suffix Python 2 era files carry.
  int64_t parse_int() {
    bool negative = false;
    if (at('-') || at('+')) negative = text_[pos_++] == '-';
    skip_space();
    if (pos_ >= text_.size() || !std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
      fail("expected an integer in the shape");
    }
    uint64_t value = 0;
    bool too_big = false;
    while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
      const uint64_t digit = static_cast<uint64_t>(text_[pos_++] - '0');
      if (value > (std::numeric_limits<uint64_t>::max() - digit) / 10) too_big = true;
      if (!too_big) value = value * 10 + digit;
    }
    if (at('L') || at('l')) ++pos_;
    if (negative && value != 0) {
      throw HeaderProblem{"negative dimension in the shape", kAllowedShape};
    }
    if (too_big || value > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      throw HeaderProblem{"dimension too large in the shape", kAllowedShape};
    }
    return static_cast<int64_t>(value);
  }

  // "()", "(3,)", "(2, 3)", "(2, 3,)"; "(3)" is an int in Python, not a tuple.
  std::vector<int64_t> parse_shape() {
    std::vector<int64_t> shape;
    expect('(');
    skip_space();
    bool trailing_comma = false;
    while (!at(')')) {
      shape.push_back(parse_int());
      skip_space();
      trailing_comma = false;
      if (!at(')')) {
        expect(',');
        trailing_comma = true;
        skip_space();
      }
    }
    if (shape.size() == 1 && !trailing_comma) fail("the shape must be a tuple, like (3,)");
    ++pos_;  // the ')'
    return shape;
  }

  const std::string& text_;
  size_t pos_ = 0;
};

// Maps a descr string to a dtype. Byte-order characters: '<' little, '=' native (taken as
// little-endian, the only hosts supported), '|' or none "not applicable" for one-byte types.
NpyDtype parse_descr(const std::string& descr) {
  const std::string shown = "descr '" + printable(descr) + "'";
  std::string code = descr;
  char order = '\0';
  if (!code.empty() && std::strchr("<>=|", code[0]) != nullptr) {
    order = code[0];
    code.erase(0, 1);
  }
  for (const DtypeInfo& info : kDtypes) {
    if (code != info.code) continue;
    if (order == '>' && info.size > 1) {
      throw HeaderProblem{shown + " is big-endian", kAllowedDescr};
    }
    const bool one_byte_order = order == '|' || order == '<' || order == '=' || order == '\0';
    const bool multi_byte_order = order == '<' || order == '=' || order == '\0';
    if (info.size == 1 ? one_byte_order : multi_byte_order) return info.dtype;
  }
  throw HeaderProblem{shown + " is not supported", kAllowedDescr};
}

struct FileCloser {
  void operator()(FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<FILE, FileCloser>;

uint32_t read_le(const unsigned char* bytes, size_t size) {
  uint32_t value = 0;
  for (size_t i = size; i-- > 0;) value = (value << 8) | bytes[i];
  return value;
}

// The full header numpy.save writes (magic, version, length, dict, padding, '\n').
std::string make_header(NpyDtype dtype, const std::vector<int64_t>& shape) {
  const DtypeInfo& info = dtype_info(dtype);
  std::string dict = std::string("{'descr': '") + info.write_order + info.code +
                     "', 'fortran_order': False, 'shape': " + shape_repr(shape) + ", }";
  if (!shape.empty()) {
    const size_t digits = std::to_string(shape[0]).size();
    dict.append(kGrowthAxisMaxDigits > digits ? kGrowthAxisMaxDigits - digits : 0, ' ');
  }
  const size_t text_size = dict.size() + 1;  // with the final '\n'
  // Like numpy's _wrap_header: the pad is 1..64 spaces, a full 64 when already aligned.
  size_t length_size = 2;
  size_t pad = kArrayAlign - (kMagicSize + 2 + length_size + text_size) % kArrayAlign;
  if (text_size + pad > 0xffff) {
    length_size = 4;
    pad = kArrayAlign - (kMagicSize + 2 + length_size + text_size) % kArrayAlign;
  }
  const size_t header_len = text_size + pad;
  if (header_len > kMaxHeaderBytes) {
    throw std::invalid_argument("write_npy: shape with " + std::to_string(shape.size()) +
                                " dimensions needs a header over 1 MiB");
  }
  std::string header(kMagic, kMagicSize);
  header += static_cast<char>(length_size == 2 ? 1 : 2);
  header += '\0';
  for (size_t i = 0; i < length_size; ++i) {
    header += static_cast<char>((header_len >> (8 * i)) & 0xff);
  }
  header += dict;
  header.append(pad, ' ');
  header += '\n';
  return header;
}

}  // namespace

const char* npy_dtype_name(NpyDtype dtype) { return dtype_info(dtype).name; }

size_t npy_dtype_size(NpyDtype dtype) { return dtype_info(dtype).size; }

int64_t NpyArray::element_count() const {
  int64_t bytes = 0;
  if (!array_bytes(shape, 1, &bytes)) {
    throw std::invalid_argument("NpyArray: invalid shape " + shape_repr(shape));
  }
  return bytes;
}

NpyArray read_npy(const std::string& path, const std::string& field) {
  const auto error = [&](const std::string& detail, const char* allowed) {
    return InputError(field, quoted(path) + " (" + detail + ")", allowed);
  };
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw error("is a folder", kAllowedFile);
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) throw error(std::string("cannot open: ") + std::strerror(errno), kAllowedFile);
  // With a known size a lying header is caught before allocating; pipes are read in chunks.
  const bool size_known = fs::is_regular_file(path, ec);
  const uint64_t file_size = size_known ? fs::file_size(path, ec) : 0;
  const bool have_size = size_known && !ec;

  unsigned char prefix[12];
  const size_t got_prefix = std::fread(prefix, 1, 8, file.get());
  if (std::memcmp(prefix, kMagic, std::min(got_prefix, kMagicSize)) != 0) {
    throw error("not a .npy file: bad magic", kAllowedMagic);
  }
  if (got_prefix < 8) {
    throw error("only " + std::to_string(got_prefix) + " bytes, too short for a .npy file",
                kAllowedMagic);
  }
  const int major = prefix[6], minor = prefix[7];
  if (minor != 0 || major < 1 || major > 3) {
    throw error("format version " + std::to_string(major) + "." + std::to_string(minor) +
                    " is not supported",
                kAllowedVersion);
  }
  const size_t length_size = major == 1 ? 2 : 4;
  if (std::fread(prefix + 8, 1, length_size, file.get()) != length_size) {
    throw error("file ends inside the header length", kAllowedHeader);
  }
  const uint32_t header_len = read_le(prefix + 8, length_size);
  const uint64_t data_offset = 8 + length_size + static_cast<uint64_t>(header_len);
  if (header_len > kMaxHeaderBytes) {
    throw error("header of " + std::to_string(header_len) + " bytes is over the 1 MiB limit",
                kAllowedHeader);
  }
  const std::string past_end =
      "header length " + std::to_string(header_len) + " runs past the end of the file";
  if (have_size && data_offset > file_size) throw error(past_end, kAllowedHeader);
  std::string header_text(header_len, '\0');
  if (std::fread(&header_text[0], 1, header_len, file.get()) != header_len) {
    throw error(past_end, kAllowedHeader);
  }

  NpyArray array;
  int64_t bytes = 0;
  try {
    const HeaderFields fields = HeaderParser(header_text).parse();
    if (fields.fortran_order) throw HeaderProblem{"fortran_order is True", kAllowedOrder};
    array.dtype = parse_descr(fields.descr);
    array.shape = fields.shape;
    if (!array_bytes(array.shape, npy_dtype_size(array.dtype), &bytes)) {
      throw HeaderProblem{"shape " + printable(shape_repr(array.shape)) + " is too large",
                          kAllowedShape};
    }
  } catch (const HeaderProblem& problem) {
    throw error(problem.detail, problem.allowed);
  }

  const std::string needed = "exactly " + std::to_string(bytes) + " data bytes for shape " +
                             printable(shape_repr(array.shape)) + " of " +
                             npy_dtype_name(array.dtype);
  // `actual` is the data size seen; `more` when only "at least that much" is known (a pipe).
  const auto size_error = [&](uint64_t actual, bool more) {
    const bool short_data = actual < static_cast<uint64_t>(bytes);
    const std::string seen = std::to_string(actual) + (more ? "+" : "") + " bytes";
    return InputError(field,
                      quoted(path) + " (data is " + seen + ", " +
                          (short_data ? "truncated" : "with extra bytes after the array") + ")",
                      needed);
  };
  const size_t want = static_cast<size_t>(bytes);
  if (have_size && file_size - data_offset != static_cast<uint64_t>(bytes)) {
    throw size_error(file_size - data_offset, false);
  }
  size_t got = 0;
  while (got < want) {
    const size_t step = have_size ? want - got : std::min(want - got, kUnknownSizeChunk);
    array.data.resize(got + step);
    const size_t n = std::fread(array.data.data() + got, 1, step, file.get());
    got += n;
    if (n < step) break;
  }
  if (std::ferror(file.get())) {
    throw error(std::string("read error: ") + std::strerror(errno), kAllowedFile);
  }
  if (got < want) throw size_error(got, false);
  if (std::fgetc(file.get()) != EOF) throw size_error(static_cast<uint64_t>(want) + 1, true);
  return array;
}

void write_npy(const std::string& path, NpyDtype dtype, const std::vector<int64_t>& shape,
               const void* bytes) {
  int64_t byte_count = 0;
  if (!array_bytes(shape, npy_dtype_size(dtype), &byte_count)) {
    throw std::invalid_argument("write_npy " + quoted(path) + ": invalid shape " +
                                shape_repr(shape));
  }
  if (byte_count > 0 && bytes == nullptr) {
    throw std::invalid_argument("write_npy " + quoted(path) + ": no data for shape " +
                                shape_repr(shape));
  }
  const std::string header = make_header(dtype, shape);
  const auto io_error = [&](const char* what) {
    return std::runtime_error("cannot " + std::string(what) + " " + quoted(path) + ": " +
                              std::strerror(errno));
  };
  FilePtr file(std::fopen(path.c_str(), "wb"));
  if (!file) throw io_error("create");
  const size_t data_size = static_cast<size_t>(byte_count);
  // One fwrite for the data: arrays may be several GB and need no staging copy.
  if (std::fwrite(header.data(), 1, header.size(), file.get()) != header.size() ||
      (data_size > 0 && std::fwrite(bytes, 1, data_size, file.get()) != data_size) ||
      std::fflush(file.get()) != 0) {
    throw io_error("write");
  }
  if (std::fclose(file.release()) != 0) throw io_error("write");
}

std::string npy_header(NpyDtype dtype, const std::vector<int64_t>& shape) {
  int64_t byte_count = 0;
  if (!array_bytes(shape, npy_dtype_size(dtype), &byte_count))
    throw std::invalid_argument("npy_header: invalid shape " + shape_repr(shape));
  return make_header(dtype, shape);
}

}  // namespace aerobatch

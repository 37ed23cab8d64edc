// Tests for the .npy reader/writer and the atomic output helpers.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#ifdef _WIN32
#include <process.h>
#define getpid _getpid
#else
#include <unistd.h>
#endif

#include "host/atomic_file.h"
#include "host/error.h"
#include "host/npy.h"

namespace aerobatch {
namespace {

namespace fs = std::filesystem;

const char kField[] = "--occupancy";

// Each test gets its own folder under testing::TempDir(), removed afterwards.
class NpyTest : public testing::Test {
 protected:
  void SetUp() override {
    const testing::TestInfo* info = testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(testing::TempDir()) /
           ("aerobatch_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
            std::to_string(static_cast<long>(getpid())));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::string write_file(const std::string& name, const std::string& bytes) const {
    const std::string file = path(name);
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return file;
  }

  fs::path dir_;
};

std::string read_file(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A .npy file of any version with the given dict text (padded to 64 bytes) and data.
std::string npy_bytes(const std::string& dict, const std::string& data, int major = 1) {
  const size_t length_size = major == 1 ? 2 : 4;
  std::string text = dict;
  while ((8 + length_size + text.size() + 1) % 64 != 0) text += ' ';
  text += '\n';
  std::string bytes("\x93NUMPY", 6);
  bytes += static_cast<char>(major);
  bytes += '\0';
  for (size_t i = 0; i < length_size; ++i) {
    bytes += static_cast<char>((text.size() >> (8 * i)) & 0xff);
  }
  return bytes + text + data;
}

std::string f4_dict(const std::string& shape) {
  return "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
}

std::vector<unsigned char> pattern(size_t size) {
  std::vector<unsigned char> bytes(size);
  for (size_t i = 0; i < size; ++i) bytes[i] = static_cast<unsigned char>(i * 7 + 1);
  return bytes;
}

// The header size a .npy file declares (magic + version + length + dict).
size_t header_size(const std::string& bytes) {
  if (bytes[6] == 1) {
    return 10 + (static_cast<unsigned char>(bytes[8]) | static_cast<unsigned char>(bytes[9]) << 8);
  }
  size_t length = 0;
  for (int i = 3; i >= 0; --i) length = (length << 8) | static_cast<unsigned char>(bytes[8 + i]);
  return 12 + length;
}

TEST_F(NpyTest, DtypeNamesAndSizes) {
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kUint8), "uint8");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kBool), "bool");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kFloat32), "float32");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kFloat64), "float64");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kInt32), "int32");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kInt64), "int64");
  EXPECT_STREQ(npy_dtype_name(NpyDtype::kUint32), "uint32");
  EXPECT_EQ(npy_dtype_size(NpyDtype::kBool), 1u);
  EXPECT_EQ(npy_dtype_size(NpyDtype::kFloat64), 8u);
  EXPECT_EQ(npy_dtype_size(NpyDtype::kUint32), 4u);
}

TEST_F(NpyTest, RoundTripsEveryDtype) {
  const NpyDtype dtypes[] = {NpyDtype::kUint8,   NpyDtype::kBool,  NpyDtype::kFloat32,
                             NpyDtype::kFloat64, NpyDtype::kInt32, NpyDtype::kInt64,
                             NpyDtype::kUint32};
  for (NpyDtype dtype : dtypes) {
    SCOPED_TRACE(npy_dtype_name(dtype));
    const std::vector<int64_t> shape = {2, 3};
    std::vector<unsigned char> data = pattern(6 * npy_dtype_size(dtype));
    if (dtype == NpyDtype::kBool) {
      for (unsigned char& b : data) b &= 1;
    }
    const std::string file = path(std::string(npy_dtype_name(dtype)) + ".npy");
    write_npy(file, dtype, shape, data.data());
    const NpyArray array = read_npy(file, kField);
    EXPECT_EQ(array.dtype, dtype);
    EXPECT_EQ(array.shape, shape);
    EXPECT_EQ(array.data, data);
    EXPECT_EQ(array.element_count(), 6);
  }
}

TEST_F(NpyTest, RoundTripsShapes) {
  const std::vector<std::vector<int64_t>> shapes = {{}, {5}, {2, 3, 4, 5}, {0, 3}, {3, 0}, {0}};
  for (const std::vector<int64_t>& shape : shapes) {
    int64_t count = 1;
    for (int64_t dim : shape) count *= dim;
    SCOPED_TRACE(testing::Message() << "ndim " << shape.size() << " count " << count);
    const std::vector<unsigned char> data = pattern(static_cast<size_t>(count) * 8);
    const std::string file = path("shape.npy");
    write_npy(file, NpyDtype::kFloat64, shape, count > 0 ? data.data() : nullptr);
    const NpyArray array = read_npy(file, kField);
    EXPECT_EQ(array.dtype, NpyDtype::kFloat64);
    EXPECT_EQ(array.shape, shape);
    EXPECT_EQ(array.element_count(), count);
    EXPECT_EQ(array.data, data);
  }
}

TEST_F(NpyTest, HeaderIs64ByteAligned) {
  const std::vector<std::vector<int64_t>> shapes = {
      {}, {1}, {123456}, {2, 3}, {1, 2, 3, 4, 5, 6, 7, 8}, {0, 3}};
  for (const std::vector<int64_t>& shape : shapes) {
    const std::string file = path("aligned.npy");
    int64_t count = 1;
    for (int64_t dim : shape) count *= dim;
    const std::vector<unsigned char> data(static_cast<size_t>(count));
    write_npy(file, NpyDtype::kUint8, shape, data.data());
    const std::string bytes = read_file(file);
    const size_t header = header_size(bytes);
    EXPECT_EQ(header % 64, 0u);
    EXPECT_EQ(bytes[header - 1], '\n');
    EXPECT_EQ(bytes.size(), header + data.size());
  }
}

TEST_F(NpyTest, HeaderBytesMatchNumpy) {
  // np.save(f, np.zeros((2, 3), np.float32)): the dict, spaces, '\n'; 128 bytes of header.
  std::string expected("\x93NUMPY\x01\x00v\x00", 10);
  expected += "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
  expected.append(128 - 1 - expected.size(), ' ');
  expected += '\n';
  ASSERT_EQ(expected.size(), 128u);
  const std::vector<float> zeros(6, 0.0f);
  const std::string file = path("numpy.npy");
  write_npy(file, NpyDtype::kFloat32, {2, 3}, zeros.data());
  const std::string bytes = read_file(file);
  ASSERT_EQ(bytes.size(), 128u + 24u);
  EXPECT_EQ(bytes.substr(0, 128), expected);

  // np.save(f, np.array(True)): a 0-D bool array.
  std::string expected_bool("\x93NUMPY\x01\x00v\x00", 10);
  expected_bool += "{'descr': '|b1', 'fortran_order': False, 'shape': (), }";
  expected_bool.append(128 - 1 - expected_bool.size(), ' ');
  expected_bool += '\n';
  const unsigned char one = 1;
  write_npy(file, NpyDtype::kBool, {}, &one);
  EXPECT_EQ(read_file(file), expected_bool + '\x01');

  // np.save(f, np.zeros(5, np.uint8)): 1-D shapes are written "(5,)".
  const std::vector<unsigned char> five(5, 0);
  write_npy(file, NpyDtype::kUint8, {5}, five.data());
  EXPECT_NE(read_file(file).find("{'descr': '|u1', 'fortran_order': False, 'shape': (5,), }"),
            std::string::npos);
}

TEST_F(NpyTest, WritesVersion2WhenHeaderIsLarge) {
  // 30000 dimensions of 1 need a header over 65535 bytes.
  const std::vector<int64_t> shape(30000, 1);
  const unsigned char value = 42;
  const std::string file = path("v2.npy");
  write_npy(file, NpyDtype::kUint8, shape, &value);
  const std::string bytes = read_file(file);
  EXPECT_EQ(bytes[6], 2);
  EXPECT_EQ(header_size(bytes) % 64, 0u);
  const NpyArray array = read_npy(file, kField);
  EXPECT_EQ(array.shape, shape);
  ASSERT_EQ(array.data.size(), 1u);
  EXPECT_EQ(array.data[0], 42);
}

TEST_F(NpyTest, ReadsVersion2And3) {
  const std::string data(12, '\x05');
  for (int major : {2, 3}) {
    const std::string file = write_file(
        "v.npy",
        npy_bytes("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }", data, major));
    const NpyArray array = read_npy(file, kField);
    EXPECT_EQ(array.dtype, NpyDtype::kInt32);
    EXPECT_EQ(array.shape, std::vector<int64_t>{3});
    EXPECT_EQ(std::string(array.data.begin(), array.data.end()), data);
  }
}

TEST_F(NpyTest, ParsesAnyKeyOrderAndWhitespace) {
  struct Case {
    const char* dict;
    NpyDtype dtype;
    std::vector<int64_t> shape;
  };
  const Case cases[] = {
      {"{'shape': (2, 3), 'fortran_order': False, 'descr': '<f4'}", NpyDtype::kFloat32, {2, 3}},
      {"{ \"descr\" : \"=f8\" ,\n\t'shape':(2,3,) , 'fortran_order':False }",
       NpyDtype::kFloat64,
       {2, 3}},
      {"{'descr': 'u1', 'fortran_order': False, 'shape': ( 6 , ), }", NpyDtype::kUint8, {6}},
      {"{'descr': '<u1', 'fortran_order': False, 'shape': (6,), }", NpyDtype::kUint8, {6}},
      {"{'descr': '<b1', 'fortran_order': False, 'shape': (6,), }", NpyDtype::kBool, {6}},
      {"{'descr': 'b1', 'fortran_order': False, 'shape': (2, 3), }", NpyDtype::kBool, {2, 3}},
      {"{'descr': '<i8', 'fortran_order': False, 'shape': (), }", NpyDtype::kInt64, {}},
      {"{'descr': '<u4', 'fortran_order': False, 'shape': (1L, 2L), }", NpyDtype::kUint32, {1, 2}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.dict);
    int64_t count = 1;
    for (int64_t dim : c.shape) count *= dim;
    const std::string data(static_cast<size_t>(count) * npy_dtype_size(c.dtype), '\x01');
    const NpyArray array = read_npy(write_file("flex.npy", npy_bytes(c.dict, data)), kField);
    EXPECT_EQ(array.dtype, c.dtype);
    EXPECT_EQ(array.shape, c.shape);
    EXPECT_EQ(array.data.size(), data.size());
  }
}

// Expects read_npy to throw an InputError for `file` naming the field and containing `text`.
void expect_input_error(const std::string& file, const std::string& text) {
  try {
    read_npy(file, kField);
    ADD_FAILURE() << "no error for " << text;
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_EQ(error.field(), kField);
    EXPECT_EQ(message.rfind(std::string(kField) + ": got ", 0), 0u) << message;
    // The details follow the quoted path (which itself must not be what matches `text`).
    const std::string value = error.value();
    ASSERT_EQ(value.rfind(quoted(file), 0), 0u) << message;
    EXPECT_NE((value.substr(quoted(file).size()) + error.allowed()).find(text), std::string::npos)
        << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST_F(NpyTest, MalformedFilesThrowInputError) {
  const std::string six_floats(24, '\0');
  const std::string good = npy_bytes(f4_dict("(2, 3)"), six_floats);
  std::string huge_header_len = good.substr(0, 10);
  huge_header_len[8] = '\xff';
  huge_header_len[9] = '\x7f';
  huge_header_len += "{'descr'";
  std::string v2_over_limit("\x93NUMPY\x02\x00\x00\x00\x20\x00", 12);  // 2 MiB header length
  std::string version9 = good;
  version9[6] = 9;

  struct Case {
    const char* name;
    std::string bytes;
    const char* text;
  };
  const Case cases[] = {
      {"empty", "", "too short"},
      {"truncated_magic", std::string("\x93NUM", 4), "too short"},
      {"wrong_magic", "PK\x03\x04 not numpy at all", "bad magic"},
      {"version9", version9, "version 9.0"},
      {"length_cut", good.substr(0, 9), "header length"},
      {"header_beyond_file", huge_header_len, "past the end"},
      {"header_over_limit", v2_over_limit, "1 MiB"},
      {"garbage_dict", npy_bytes("{'descr': <f4 !!}", ""), "malformed header"},
      {"not_a_dict", npy_bytes("[1, 2, 3]", ""), "malformed header"},
      {"binary_garbage", npy_bytes(std::string("\0\xff{\x01'", 5), ""), "malformed header"},
      {"unterminated", npy_bytes("{'descr': '<f4", ""), "unterminated"},
      {"escaped_string",
       npy_bytes("{'descr': '<\\x66\\x34', 'fortran_order': False, 'shape': (6,), }", ""),
       "escape"},
      {"missing_key", npy_bytes("{'descr': '<f4', 'shape': (2, 3)}", six_floats), "keys"},
      {"extra_key",
       npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'x': 1}", ""),
       "unexpected key 'x'"},
      {"repeated_key",
       npy_bytes("{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2,)}", ""),
       "repeated"},
      {"text_after_dict", npy_bytes(f4_dict("(2, 3)") + " x", six_floats), "after the dict"},
      {"shape_not_tuple", npy_bytes(f4_dict("(3)"), std::string(12, '\0')), "tuple"},
      {"shape_list", npy_bytes(f4_dict("[2, 3]"), six_floats), "malformed header"},
      {"fortran_order_true",
       npy_bytes("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", six_floats),
       "fortran_order is True"},
      {"fortran_order_int",
       npy_bytes("{'descr': '<f4', 'fortran_order': 0, 'shape': (2, 3), }", six_floats),
       "True or False"},
      {"big_endian",
       npy_bytes("{'descr': '>f4', 'fortran_order': False, 'shape': (2, 3), }", six_floats),
       "big-endian"},
      {"complex",
       npy_bytes("{'descr': '<c8', 'fortran_order': False, 'shape': (2, 3), }", six_floats),
       "'<c8' is not supported"},
      {"object", npy_bytes("{'descr': '|O', 'fortran_order': False, 'shape': (1,), }", "12345678"),
       "not supported"},
      {"structured",
       npy_bytes("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (1,), }", "1234"),
       "structured"},
      {"negative_shape", npy_bytes(f4_dict("(2, -3)"), six_floats), "negative"},
      {"huge_dimension", npy_bytes(f4_dict("(99999999999999999999999,)"), ""), "too large"},
      {"overflowing_shape", npy_bytes(f4_dict("(4294967296, 4294967296)"), ""), "too large"},
      {"overflow_with_zero", npy_bytes(f4_dict("(0, 4294967296, 4294967296)"), ""), "too large"},
      {"data_truncated", npy_bytes(f4_dict("(2, 3)"), six_floats.substr(0, 23)), "truncated"},
      {"trailing_data", npy_bytes(f4_dict("(2, 3)"), six_floats + "x"), "extra bytes"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    expect_input_error(write_file(std::string(c.name) + ".npy", c.bytes), c.text);
  }
  expect_input_error(path("missing.npy"), "cannot open");
  expect_input_error(dir_.string(), "folder");
}

TEST_F(NpyTest, NeverCrashesOnDamagedFiles) {
  const std::vector<unsigned char> data = pattern(24);
  const std::string file = path("good.npy");
  write_npy(file, NpyDtype::kFloat32, {2, 3}, data.data());
  const std::string good = read_file(file);
  // Every truncation must be reported, never read out of bounds.
  for (size_t size = 0; size < good.size(); ++size) {
    const std::string cut = write_file("cut.npy", good.substr(0, size));
    EXPECT_THROW(read_npy(cut, kField), InputError) << "size " << size;
  }
  // Any byte of the header replaced by anything: either a valid read or an InputError.
  for (size_t at = 0; at < header_size(good); ++at) {
    for (int value : {0x00, 0x27, 0x2c, 0x29, 0x2d, 0x39, 0xff}) {  // NUL ' , ) - 9 0xff
      std::string damaged = good;
      damaged[at] = static_cast<char>(value);
      const std::string bad = write_file("bad.npy", damaged);
      try {
        read_npy(bad, kField);
      } catch (const InputError&) {
      }
    }
  }
}

TEST_F(NpyTest, WriteRejectsBadShapeAndMissingFolder) {
  const unsigned char byte = 0;
  EXPECT_THROW(write_npy(path("neg.npy"), NpyDtype::kUint8, {-1}, &byte), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path("neg.npy")));
  try {
    write_npy(path("no/such/folder/a.npy"), NpyDtype::kUint8, {1}, &byte);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("a.npy"), std::string::npos) << error.what();
  }
}

TEST_F(NpyTest, AtomicFileSetCommitRenames) {
  const std::string a = path("a.npy"), b = path("b.npy");
  const unsigned char byte = 7;
  {
    AtomicFileSet files;
    const std::string temp_a = files.temp_path_for(a);
    EXPECT_EQ(temp_a, a + ".tmp-" + std::to_string(static_cast<long>(getpid())));
    EXPECT_EQ(files.temp_path_for(a), temp_a);
    write_npy(temp_a, NpyDtype::kUint8, {1}, &byte);
    write_npy(files.temp_path_for(b), NpyDtype::kUint8, {1}, &byte);
    EXPECT_FALSE(fs::exists(a));
    files.commit();
    EXPECT_FALSE(fs::exists(temp_a));
  }
  EXPECT_EQ(read_npy(a, kField).data, std::vector<unsigned char>{7});
  EXPECT_EQ(read_npy(b, kField).data, std::vector<unsigned char>{7});
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 2);
}

TEST_F(NpyTest, AtomicFileSetWithoutCommitLeavesNothing) {
  const std::string a = path("a.npy");
  const unsigned char byte = 7;
  try {
    AtomicFileSet files;
    write_npy(files.temp_path_for(a), NpyDtype::kUint8, {1}, &byte);
    EXPECT_TRUE(fs::exists(files.temp_path_for(a)));
    throw std::runtime_error("simulated failure before commit");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(NpyTest, AtomicFileSetCommitFailureRemovesTemporaries) {
  const std::string never_written = path("never.npy"), written = path("written.npy");
  const unsigned char byte = 7;
  AtomicFileSet files;
  files.temp_path_for(never_written);
  write_npy(files.temp_path_for(written), NpyDtype::kUint8, {1}, &byte);
  try {
    files.commit();
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("never.npy"), std::string::npos) << error.what();
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(NpyTest, CheckWritableOutput) {
  EXPECT_NO_THROW(check_writable_output("--out", path("out.npy")));
  try {
    check_writable_output("--out", path("missing/out.npy"));
    ADD_FAILURE() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.field(), "--out");
    EXPECT_EQ(error.value(), quoted(path("missing/out.npy")));
    EXPECT_EQ(error.allowed(), "a writable path whose folder exists");
  }
  EXPECT_THROW(check_writable_output("--out", dir_.string()), InputError);
  EXPECT_THROW(check_writable_output("--out", ""), InputError);
}

}  // namespace
}  // namespace aerobatch

// PCD reader tests: binary and ascii records, field offsets and types, and every malformed-input
// error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/data/pcd.hpp"

using namespace td::engine;
using namespace td::engine::data;
namespace fs = std::filesystem;

namespace {

template <class T>
void put(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}

// nuPlan MergedPointCloud layout (x y z intensity ring lidar_info), with ring as U2 and lidar_info
// as U1 so that records are 19 bytes and every field after intensity sits at an unaligned offset.
std::string nuplanStyleBinary(int n, const std::string& tail = "") {
  std::string s =
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\nFIELDS x y z intensity ring lidar_info\nSIZE 4 4 4 4 2 1\nTYPE F F F F U U\n"
      "COUNT 1 1 1 1 1 1\nWIDTH " +
      std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) +
      "\nDATA binary\n";
  for (int i = 0; i < n; ++i) {
    put<float>(s, 1.5f * i), put<float>(s, -2.0f * i), put<float>(s, 0.25f + i);
    put<float>(s, 10.0f + i), put<uint16_t>(s, static_cast<uint16_t>(100 + i)), put<uint8_t>(s, 3);
  }
  return s + tail;
}

std::string errorOf(const std::string& bytes, const std::string& file = "cloud.pcd") {
  try {
    parsePcd(bytes, file);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << bytes.substr(0, 300);
  return "";
}

}  // namespace

TEST(Pcd, BinaryNuplanLayout) {
  const PcdPoints p = parsePcd(nuplanStyleBinary(3), "a.pcd");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_TRUE(p.hasIntensity);
  EXPECT_EQ(p.header.recordBytes(), 19u);
  EXPECT_EQ(p.header.field("ring")->offset, 16u);
  EXPECT_EQ(p.header.field("lidar_info")->offset, 18u);
  EXPECT_EQ(p.header.version, "0.7");
  for (int i = 0; i < 3; ++i) {
    EXPECT_FLOAT_EQ(p.xyzi[4 * i + 0], 1.5f * i);
    EXPECT_FLOAT_EQ(p.xyzi[4 * i + 1], -2.0f * i);
    EXPECT_FLOAT_EQ(p.xyzi[4 * i + 2], 0.25f + i);
    EXPECT_FLOAT_EQ(p.xyzi[4 * i + 3], 10.0f + i);
  }
}

TEST(Pcd, TrailingBytesAfterLastRecordAreIgnored) {
  // nuplan-devkit pointcloud.py: "There is garbage data at the end of the stream, usually all
  // b'\x00'".
  const PcdPoints p = parsePcd(nuplanStyleBinary(2, std::string(37, '\0')), "a.pcd");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_FLOAT_EQ(p.xyzi[4], 1.5f);
}

TEST(Pcd, BinaryMixedTypesCountsAndOrder) {
  // intensity (U1) first, a 3-element normal before x, x/y/z as doubles; no VERSION and no POINTS
  // line.
  std::string s =
      "FIELDS intensity normal x y z\nSIZE 1 4 8 8 8\nTYPE U F F F F\nCOUNT 1 3 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nDATA binary\n";
  for (int i = 0; i < 2; ++i) {
    put<uint8_t>(s, static_cast<uint8_t>(200 + i));
    put<float>(s, 9.f), put<float>(s, 9.f), put<float>(s, 9.f);
    put<double>(s, 100.125 + i), put<double>(s, -7.5), put<double>(s, 2.0 * i);
  }
  const PcdPoints p = parsePcd(s, "m.pcd");
  EXPECT_EQ(p.header.points, 2);  // POINTS absent: WIDTH * HEIGHT
  EXPECT_EQ(p.header.recordBytes(), 1u + 12u + 24u);
  EXPECT_EQ(p.header.field("x")->offset, 13u);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_FLOAT_EQ(p.xyzi[0], 100.125f);
  EXPECT_FLOAT_EQ(p.xyzi[1], -7.5f);
  EXPECT_FLOAT_EQ(p.xyzi[2], 0.0f);
  EXPECT_FLOAT_EQ(p.xyzi[3], 200.0f);
  EXPECT_FLOAT_EQ(p.xyzi[4], 101.125f);
  EXPECT_FLOAT_EQ(p.xyzi[6], 2.0f);
  EXPECT_FLOAT_EQ(p.xyzi[7], 201.0f);
}

TEST(Pcd, SignedIntegerFields) {
  std::string s =
      "FIELDS x y z intensity\nSIZE 2 4 1 8\nTYPE I I I I\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA "
      "binary\n";
  put<int16_t>(s, -300), put<int32_t>(s, 70000), put<int8_t>(s, -5), put<int64_t>(s, -9);
  const PcdPoints p = parsePcd(s, "i.pcd");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p.xyzi[0], -300.f);
  EXPECT_EQ(p.xyzi[1], 70000.f);
  EXPECT_EQ(p.xyzi[2], -5.f);
  EXPECT_EQ(p.xyzi[3], -9.f);
}

TEST(Pcd, AsciiWithCommentsCrlfAndOrganisedCloud) {
  const std::string s =
      "# written by hand\r\nVERSION .7\r\nFIELDS x y z rgb intensity\r\nSIZE 4 4 4 4 4\r\nTYPE F F "
      "F U F\r\n"
      "COUNT 1 1 1 1 1\r\nWIDTH 2\r\nHEIGHT 2\r\nVIEWPOINT 0 0 0 1 0 0 0\r\nPOINTS 4\r\nDATA "
      "ascii\r\n"
      "1 2 3 0 0.5\r\n-1 -2 -3 0 1e2\r\n\r\n4.25 0 0 7 2\r\nnan 1 1 0 3\r\n";
  const PcdPoints p = parsePcd(s, "a.pcd");
  EXPECT_EQ(p.header.encoding, PcdEncoding::kAscii);
  EXPECT_EQ(p.header.version, ".7");
  ASSERT_EQ(p.size(), 3u);  // the NaN record is dropped
  EXPECT_EQ(p.droppedNonFinite, 1u);
  const float want[12] = {1, 2, 3, 0.5f, -1, -2, -3, 100, 4.25f, 0, 0, 2};
  for (int i = 0; i < 12; ++i) EXPECT_FLOAT_EQ(p.xyzi[i], want[i]) << i;
}

TEST(Pcd, NoIntensityGivesZeroAndNonFiniteBinaryPointsDropped) {
  std::string s =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n";
  const float nan = std::numeric_limits<float>::quiet_NaN(),
              inf = std::numeric_limits<float>::infinity();
  put(s, 1.f), put(s, 2.f), put(s, 3.f);
  put(s, nan), put(s, 0.f), put(s, 0.f);
  put(s, 0.f), put(s, 0.f), put(s, inf);
  const PcdPoints p = parsePcd(s, "n.pcd");
  EXPECT_FALSE(p.hasIntensity);
  EXPECT_EQ(p.droppedNonFinite, 2u);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p.xyzi[3], 0.f);
  EXPECT_EQ(p.xyzi[2], 3.f);
}

TEST(Pcd, EmptyCloud) {
  const PcdPoints p = parsePcd(nuplanStyleBinary(0), "e.pcd");
  EXPECT_EQ(p.size(), 0u);
}

TEST(Pcd, ReadsFromDiskAndNamesMissingFile) {
  const std::string path =
      (fs::temp_directory_path() / ("td_pcd_" + std::to_string(::getpid()) + ".pcd")).string();
  writeFileAtomic(path, nuplanStyleBinary(5));
  EXPECT_EQ(readPcd(path).size(), 5u);
  fs::remove(path);
  try {
    readPcd(path);
    FAIL() << "missing file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
}

TEST(Pcd, MalformedHeadersNameTheKeyword) {
  const std::string ok =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA binary\n";
  EXPECT_EQ(parsePcd(ok, "ok.pcd").size(), 0u);
  auto has = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << "message: " << msg << "\nwanted: " << part;
  };
  auto swap = [&](const std::string& from, const std::string& to) {
    std::string s = ok;
    s.replace(s.find(from), from.size(), to);
    return errorOf(s, "bad.pcd");
  };
  has(errorOf("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\n", "bad.pcd"),
      "bad.pcd: PCD header 'DATA': missing");
  has(errorOf("hello world\n"), "unknown header keyword");
  has(swap("SIZE 4 4 4\n", ""), "'SIZE': missing");
  has(swap("SIZE 4 4 4", "SIZE 4 4"), "'SIZE': 2 values for 3 FIELDS");
  has(swap("TYPE F F F", "TYPE F F"), "'TYPE': 2 values for 3 FIELDS");
  has(swap("TYPE F F F", "TYPE F X F"), "'TYPE': field 'y': 'X' is not I, U or F");
  has(swap("SIZE 4 4 4", "SIZE 4 2 4"), "'SIZE': field 'y': 2 bytes is not valid for TYPE F");
  has(swap("SIZE 4 4 4", "SIZE 4 four 4"), "'SIZE': 'four' is not a non-negative integer");
  has(swap("WIDTH 0\n", "COUNT 1 1\nWIDTH 0\n"), "'COUNT': 2 values for 3 FIELDS");
  has(swap("WIDTH 0\n", "COUNT 1 0 1\nWIDTH 0\n"), "'COUNT': field 'y': count must be at least 1");
  has(swap("POINTS 0", "POINTS 4"), "'POINTS': 4 is not WIDTH * HEIGHT = 0");
  has(swap("HEIGHT 1", "HEIGHT 0"), "'HEIGHT': must be at least 1");
  has(swap("WIDTH 0", "WIDTH -3"), "'WIDTH': '-3' is not a non-negative integer");
  has(swap("DATA binary", "DATA binary_compressed"), "'DATA': binary_compressed is not supported");
  has(swap("DATA binary", "DATA zip"), "'DATA': 'zip' is not ascii or binary");
  has(swap("FIELDS x y z", "FIELDS x y y"), "'FIELDS': field 'y' given twice");
  has(swap("FIELDS x y z", "FIELDS x y w"), "'FIELDS': no field 'z'");
  has(swap("HEIGHT 1\n", "HEIGHT 1\nHEIGHT 1\n"), "'HEIGHT': given twice");
}

TEST(Pcd, MalformedDataIsRefused) {
  auto has = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << "message: " << msg << "\nwanted: " << part;
  };
  std::string cut = nuplanStyleBinary(4);
  cut.resize(cut.size() - 5);
  has(errorOf(cut, "cut.pcd"),
      "cut.pcd: PCD data truncated: POINTS 4 x 19 bytes per record needs 76 bytes, the file has "
      "71");
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nDATA ascii\n";
  has(errorOf(head + "1 2 3\n4 5\n"), "PCD data line 2: expected 3 values (FIELDS x COUNT), got 2");
  has(errorOf(head + "1 2 3\n4 5 x6\n"), "PCD data line 2: 'x6' is not a number");
  has(errorOf(head + "1 2 3\n"), "PCD data truncated: POINTS 2 but 1 records");
  has(errorOf(head + "1 2 3\n4 5 6\n7 8 9\n"), "more records than POINTS 2");
}

// Hostile headers (issue 16): the header's sizes are claims that are checked against the data before
// anything is allocated, and no product of header numbers may overflow or wrap.
namespace {
std::string header(const std::string& points, const std::string& data, const std::string& size = "4 4 4",
                   const std::string& count = "1 1 1", const std::string& width = "") {
  return "FIELDS x y z\nSIZE " + size + "\nTYPE F F F\nCOUNT " + count + "\nWIDTH " +
         (width.empty() ? points : width) + "\nHEIGHT 1\nPOINTS " + points + "\nDATA " + data + "\n";
}
}  // namespace

TEST(Pcd, HugePointCountWithTinyDataIsTruncationNotAllocation) {
  // 4e18 points claimed, 12 bytes given: an allocation of 4 floats per claimed point would throw
  // std::bad_alloc (or length_error) instead of naming the file.
  const std::string big = "4000000000000000000";
  std::string bin = header(big, "binary");
  put<float>(bin, 1.f), put<float>(bin, 2.f), put<float>(bin, 3.f);
  EXPECT_NE(errorOf(bin).find("PCD header 'POINTS'"), std::string::npos) << errorOf(bin);  // 12 B * 4e18 overflows
  std::string bin2 = header("1000000000000", "binary");
  put<float>(bin2, 1.f), put<float>(bin2, 2.f), put<float>(bin2, 3.f);
  EXPECT_NE(errorOf(bin2).find("PCD data truncated"), std::string::npos) << errorOf(bin2);
  const std::string asc = header("1000000000000", "ascii") + "1 2 3\n";
  EXPECT_NE(errorOf(asc).find("PCD data truncated: POINTS 1000000000000 but 1 records"), std::string::npos)
      << errorOf(asc);
}

TEST(Pcd, WidthTimesHeightOverflowIsRefused) {
  const std::string s = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967296\nDATA binary\n";
  EXPECT_NE(errorOf(s).find("WIDTH * HEIGHT overflows"), std::string::npos) << errorOf(s);
}

TEST(Pcd, SizeAndCountDoNotWrapWhenNarrowed) {
  // 4294967300 = 2^32 + 4 would read as SIZE 4 after a cast to int; 2^32 + 1 as COUNT 1.
  EXPECT_NE(errorOf(header("1", "ascii", "4294967300 4 4") + "1 2 3\n").find("PCD header 'SIZE'"),
            std::string::npos);
  EXPECT_NE(errorOf(header("1", "ascii", "4 4 4", "4294967297 1 1") + "1 2 3\n").find("PCD header 'COUNT'"),
            std::string::npos);
  // A record of 2^20 elements of 8 bytes times 2^50 points must not overflow the size check.
  const std::string s = header("1125899906842624", "binary", "8 4 4", "1048576 1 1");
  EXPECT_NE(errorOf(s).find("PCD header 'POINTS'"), std::string::npos) << errorOf(s);
}

TEST(Pcd, DoubleBeyondFloatRangeIsDroppedNotInfinite) {
  // Found by tests/fuzz/fuzz_pcd: a finite F8 value of 1e300 became an infinite float32 coordinate.
  std::string s = "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nDATA binary\n";
  put<double>(s, 1e300), put<double>(s, 2.0), put<double>(s, 3.0);
  put<double>(s, 4.0), put<double>(s, 5.0), put<double>(s, 6.0);
  const PcdPoints p = parsePcd(s, "d.pcd");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p.droppedNonFinite, 1u);
  EXPECT_EQ(p.xyzi[0], 4.0f);
}

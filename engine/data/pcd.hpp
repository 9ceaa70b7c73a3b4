// Point Cloud Data (.pcd, PCL v0.7) reader: header parsing and x, y, z, intensity extraction.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace td::engine::data {

// How the point records follow the header (PCD `DATA` line).
enum class PcdEncoding { kAscii, kBinary };

// One PCD field: FIELDS name, SIZE bytes per element, TYPE (I signed, U unsigned, F float), COUNT
// elements. `offset` is the byte offset inside a binary record, or the value index inside an ascii
// line.
struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  size_t offset = 0;
};

struct PcdHeader {
  std::string version;  // "" when the file has no VERSION line
  std::vector<PcdField> fields;
  int64_t width = 0, height = 0, points = 0;
  PcdEncoding encoding = PcdEncoding::kBinary;
  size_t dataOffset = 0;        // byte offset of the first record (just after the DATA line)
  size_t recordBytes() const;   // binary record size: sum of size * count
  size_t recordValues() const;  // ascii values per line: sum of count
  const PcdField* field(const std::string& name) const;  // nullptr if absent
};

// Parses the header of `bytes` (a whole .pcd file). Throws InputError(file, ...) naming the header
// keyword at fault, e.g. "PCD header 'SIZE': 3 values for 4 FIELDS".
PcdHeader parsePcdHeader(const std::string& bytes, const std::string& file);

// The points as float32 x, y, z, intensity in file order (the sensor frame the file is written in).
struct PcdPoints {
  PcdHeader header;
  std::vector<float> xyzi;    // 4 floats per kept point
  bool hasIntensity = false;  // false: the file has no `intensity` field and intensity is 0
  size_t droppedNonFinite =
      0;  // records dropped because x, y or z is NaN, infinite or beyond float32 range (PCL "not dense")
  size_t size() const { return xyzi.size() / 4; }
};

// Decodes a whole .pcd file. x, y and z are required; `intensity` is optional; a field with COUNT >
// 1 contributes its first element. DATA ascii and binary (little-endian records) are read; extra
// bytes after the last binary record are ignored (nuPlan's files carry zero padding there, see
// nuplan-devkit pointcloud.py). binary_compressed is refused with a clear error.
// Throws InputError(file, ...) on any malformed header or data.
PcdPoints parsePcd(const std::string& bytes, const std::string& file);
PcdPoints readPcd(const std::string& path);

}  // namespace td::engine::data

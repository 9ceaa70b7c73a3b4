// PCD reader: header keywords per the PCL v0.7 file-format spec, ascii/binary records to float
// xyzi.
#include "engine/data/pcd.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace td::engine::data {

size_t PcdHeader::recordBytes() const {
  size_t n = 0;
  for (const auto& f : fields) n += static_cast<size_t>(f.size) * static_cast<size_t>(f.count);
  return n;
}

size_t PcdHeader::recordValues() const {
  size_t n = 0;
  for (const auto& f : fields) n += static_cast<size_t>(f.count);
  return n;
}

const PcdField* PcdHeader::field(const std::string& name) const {
  for (const auto& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

namespace {

std::vector<std::string> splitWords(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// A non-negative integer header value, or an error naming the keyword.
int64_t parseCount(const std::string& file, const std::string& key, const std::string& word) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(word.c_str(), &end, 10);
  if (word.empty() || *end != '\0' || errno != 0 || v < 0)
    throw InputError(file,
                     "PCD header '" + key + "': '" + word + "' is not a non-negative integer");
  return v;
}

// Elements per field. PCL clouds carry at most a few hundred (FPFH histograms: 33, VFH: 308); the
// cap keeps size * count * fields far from overflowing size_t.
constexpr int64_t kMaxCount = 1 << 20;

[[noreturn]] void headerFail(const std::string& file, const std::string& key,
                             const std::string& problem) {
  throw InputError(file, "PCD header '" + key + "': " + problem);
}

// One element of a binary record as double (little-endian host, which is what PCL writes on
// x86/ARM).
double readElement(const char* p, char type, int size) {
  switch (type) {
    case 'F':
      if (size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'I':
      if (size == 1) return static_cast<int8_t>(*p);
      if (size == 2) {
        int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (size == 4) {
        int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        int64_t v;
        std::memcpy(&v, p, 8);
        return static_cast<double>(v);
      }
    default:  // 'U'
      if (size == 1) return static_cast<uint8_t>(*p);
      if (size == 2) {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (size == 4) {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        uint64_t v;
        std::memcpy(&v, p, 8);
        return static_cast<double>(v);
      }
  }
}

}  // namespace

PcdHeader parsePcdHeader(const std::string& bytes, const std::string& file) {
  PcdHeader h;
  std::map<std::string, std::vector<std::string>> kv;
  size_t pos = 0;
  bool haveData = false;
  while (pos < bytes.size()) {
    size_t eol = bytes.find('\n', pos);
    const size_t next = eol == std::string::npos ? bytes.size() : eol + 1;
    std::string line = bytes.substr(pos, (eol == std::string::npos ? bytes.size() : eol) - pos);
    pos = next;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto words = splitWords(line);
    if (words.empty() || words[0][0] == '#') continue;
    const std::string key = upper(words[0]);
    static const char* const kKnown[] = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                         "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    bool known = false;
    for (const char* k : kKnown) known = known || key == k;
    if (!known)
      headerFail(file, words[0], "unknown header keyword (not a PCD file, or a corrupt header)");
    if (kv.count(key)) headerFail(file, key, "given twice");
    kv[key] = std::vector<std::string>(words.begin() + 1, words.end());
    if (key == "DATA") {
      h.dataOffset = pos;
      haveData = true;
      break;
    }
  }
  if (!haveData)
    throw InputError(file, "PCD header 'DATA': missing (not a PCD file, or truncated header)");

  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT"})
    if (!kv.count(k)) headerFail(file, k, "missing");
  if (kv.count("VERSION") && !kv["VERSION"].empty()) h.version = kv["VERSION"][0];

  const auto& names = kv["FIELDS"];
  if (names.empty()) headerFail(file, "FIELDS", "no field names");
  const auto& sizes = kv["SIZE"];
  const auto& types = kv["TYPE"];
  const std::vector<std::string> ones(names.size(), "1");
  const auto& counts = kv.count("COUNT") ? kv["COUNT"] : ones;  // COUNT is optional, default 1
  const std::string nf = std::to_string(names.size());
  if (sizes.size() != names.size())
    headerFail(file, "SIZE", std::to_string(sizes.size()) + " values for " + nf + " FIELDS");
  if (types.size() != names.size())
    headerFail(file, "TYPE", std::to_string(types.size()) + " values for " + nf + " FIELDS");
  if (counts.size() != names.size())
    headerFail(file, "COUNT", std::to_string(counts.size()) + " values for " + nf + " FIELDS");
  size_t offset = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    PcdField f;
    f.name = names[i];
    for (size_t k = 0; k < i; ++k)
      if (names[k] == f.name) headerFail(file, "FIELDS", "field '" + f.name + "' given twice");
    // Range-checked before the narrowing cast: SIZE 4294967300 must not wrap to 4.
    const int64_t size = parseCount(file, "SIZE", sizes[i]);
    if (size > 8)
      headerFail(file, "SIZE", "field '" + f.name + "': " + sizes[i] + " bytes is not 1, 2, 4 or 8");
    f.size = static_cast<int>(size);
    if (types[i].size() != 1 || std::string("IUF").find(upper(types[i])[0]) == std::string::npos)
      headerFail(file, "TYPE", "field '" + f.name + "': '" + types[i] + "' is not I, U or F");
    f.type = upper(types[i])[0];
    const bool okSize = f.type == 'F' ? (f.size == 4 || f.size == 8)
                                      : (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8);
    if (!okSize)
      headerFail(file, "SIZE",
                 "field '" + f.name + "': " + std::to_string(f.size) +
                     " bytes is not valid for TYPE " + std::string(1, f.type));
    const int64_t count = parseCount(file, "COUNT", counts[i]);
    if (count < 1) headerFail(file, "COUNT", "field '" + f.name + "': count must be at least 1");
    if (count > kMaxCount)
      headerFail(file, "COUNT", "field '" + f.name + "': " + counts[i] + " elements is more than " +
                                    std::to_string(kMaxCount));
    f.count = static_cast<int>(count);
    f.offset = offset;
    offset += static_cast<size_t>(f.size) * static_cast<size_t>(f.count);
    h.fields.push_back(f);
  }

  const auto single = [&](const char* key) -> const std::string& {
    if (kv[key].size() != 1) headerFail(file, key, "expected one value");
    return kv[key][0];
  };
  h.width = parseCount(file, "WIDTH", single("WIDTH"));
  h.height = parseCount(file, "HEIGHT", single("HEIGHT"));
  if (h.height < 1) headerFail(file, "HEIGHT", "must be at least 1");
  if (h.width > 0 && h.height > std::numeric_limits<int64_t>::max() / h.width)
    headerFail(file, "WIDTH", "WIDTH * HEIGHT overflows");
  // POINTS is redundant with WIDTH * HEIGHT in v0.7; older writers omit it.
  h.points = kv.count("POINTS") ? parseCount(file, "POINTS", single("POINTS")) : h.width * h.height;
  if (h.points != h.width * h.height)
    headerFail(file, "POINTS",
               std::to_string(h.points) +
                   " is not WIDTH * HEIGHT = " + std::to_string(h.width * h.height));
  const std::string data = single("DATA");
  if (data == "ascii")
    h.encoding = PcdEncoding::kAscii;
  else if (data == "binary")
    h.encoding = PcdEncoding::kBinary;
  else if (data == "binary_compressed")
    headerFail(file, "DATA",
               "binary_compressed is not supported (convert it with "
               "`pcl_convert_pcd_ascii_binary in.pcd out.pcd 1` to binary)");
  else
    headerFail(file, "DATA", "'" + data + "' is not ascii or binary");
  return h;
}

PcdPoints parsePcd(const std::string& bytes, const std::string& file) {
  PcdPoints out;
  out.header = parsePcdHeader(bytes, file);
  const PcdHeader& h = out.header;
  const PcdField* fx = h.field("x");
  const PcdField* fy = h.field("y");
  const PcdField* fz = h.field("z");
  if (!fx || !fy || !fz)
    throw InputError(file, std::string("PCD header 'FIELDS': no field '") +
                               (!fx   ? "x"
                                : !fy ? "y"
                                      : "z") +
                               "' (x, y and z are required)");
  const PcdField* fi = h.field("intensity");
  out.hasIntensity = fi != nullptr;
  const size_t n = static_cast<size_t>(h.points);
  const size_t have = bytes.size() - h.dataOffset;
  // The header's POINTS is only a claim: the data size is checked (binary) or the reservation bounded
  // by what the bytes can hold (ascii: at least two bytes per value) before anything is allocated.
  if (h.encoding == PcdEncoding::kBinary) {
    const size_t rec = h.recordBytes();
    if (n > 0 && rec > std::numeric_limits<size_t>::max() / n)
      throw InputError(file, "PCD header 'POINTS': " + std::to_string(n) + " records of " +
                                 std::to_string(rec) + " bytes overflow");
    if (have < rec * n)
      throw InputError(file, "PCD data truncated: POINTS " + std::to_string(n) + " x " +
                                 std::to_string(rec) + " bytes per record needs " +
                                 std::to_string(rec * n) + " bytes, the file has " +
                                 std::to_string(have));
    out.xyzi.reserve(n * 4);
  } else {
    const size_t fit = have / (2 * std::max<size_t>(1, h.recordValues())) + 1;
    out.xyzi.reserve(std::min(n, fit) * 4);
  }
  // Finiteness is judged after the conversion to float32: an F8 (or U8) value beyond float range
  // would otherwise become an infinite coordinate in the output.
  const auto toFloat = [](double v) {
    return std::isfinite(v) && std::abs(v) <= std::numeric_limits<float>::max() ? static_cast<float>(v)
                                                                                 : std::numeric_limits<float>::infinity();
  };
  auto keep = [&](double x, double y, double z, double in) {
    const float fx = toFloat(x), fy = toFloat(y), fz = toFloat(z), fin = toFloat(in);
    if (!std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(fz)) {
      ++out.droppedNonFinite;
      return;
    }
    out.xyzi.push_back(fx);
    out.xyzi.push_back(fy);
    out.xyzi.push_back(fz);
    out.xyzi.push_back(std::isfinite(fin) ? fin : 0.0f);
  };

  if (h.encoding == PcdEncoding::kBinary) {
    const size_t rec = h.recordBytes();
    const char* base = bytes.data() + h.dataOffset;
    for (size_t i = 0; i < n; ++i) {
      const char* r = base + i * rec;
      keep(readElement(r + fx->offset, fx->type, fx->size),
           readElement(r + fy->offset, fy->type, fy->size),
           readElement(r + fz->offset, fz->type, fz->size),
           fi ? readElement(r + fi->offset, fi->type, fi->size) : 0.0);
    }
    return out;
  }

  // ASCII: one record per line, values in FIELDS order, COUNT values per field.
  std::vector<size_t> first(h.fields.size());
  size_t v = 0;
  for (size_t k = 0; k < h.fields.size(); ++k)
    first[k] = v, v += static_cast<size_t>(h.fields[k].count);
  const size_t perLine = v;
  const auto idx = [&](const PcdField* f) {
    return first[static_cast<size_t>(f - h.fields.data())];
  };
  const size_t ix = idx(fx), iy = idx(fy), iz = idx(fz), ii = fi ? idx(fi) : 0;
  // Tokens are scanned in place (no per-line strings): ascii clouds of 1e5 points stay fast.
  const char* p = bytes.data() + h.dataOffset;
  const char* const end = bytes.data() + bytes.size();
  const auto space = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
  };
  size_t record = 0, lineNo = 0;
  std::vector<double> vals(perLine);
  while (p < end) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (!eol) eol = end;
    ++lineNo;
    size_t k = 0;
    for (const char* t = p;;) {
      while (t < eol && space(*t)) ++t;
      if (t == eol) break;
      const char* tokEnd = t;
      while (tokEnd < eol && !space(*tokEnd)) ++tokEnd;
      if (k < perLine) {
        // std::string's buffer is NUL-terminated, so strtod cannot run past the data.
        char* stop = nullptr;
        vals[k] = std::strtod(t, &stop);
        if (stop != tokEnd)
          throw InputError(file, "PCD data line " + std::to_string(lineNo) + ": '" +
                                     std::string(t, tokEnd) + "' is not a number");
      }
      ++k;
      t = tokEnd;
    }
    p = eol + 1;
    if (k == 0) continue;
    if (record == n)
      throw InputError(file, "PCD data: more records than POINTS " + std::to_string(n) +
                                 " (data line " + std::to_string(lineNo) + ")");
    if (k != perLine)
      throw InputError(file, "PCD data line " + std::to_string(lineNo) + ": expected " +
                                 std::to_string(perLine) + " values (FIELDS x COUNT), got " +
                                 std::to_string(k));
    keep(vals[ix], vals[iy], vals[iz], fi ? vals[ii] : 0.0);
    ++record;
  }
  if (record != n)
    throw InputError(file, "PCD data truncated: POINTS " + std::to_string(n) + " but " +
                               std::to_string(record) + " records");
  return out;
}

PcdPoints readPcd(const std::string& path) {
  return parsePcd(readFile(path), path);
}

}  // namespace td::engine::data

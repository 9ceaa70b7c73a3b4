// ZIP (PKWARE APPNOTE 6.3) subset: what PyTorch's and Python's zipfile writers produce. Every length read
// from the file is checked against the bytes that remain before it is used.
#include "engine/runtime/zip_archive.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <limits>

#include "engine/core/error.hpp"

namespace td::engine::runtime {

namespace {
constexpr uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50;
constexpr uint32_t kZip64EndSig = 0x06064b50, kZip64LocatorSig = 0x07064b50;
constexpr uint64_t kMaxEntries = 1u << 20;

uint64_t le(std::string_view b, uint64_t pos, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(b[pos + i])) << (8 * i);
  return v;
}
// True when [pos, pos + n) lies inside a buffer of `size` bytes (no overflow).
bool inside(uint64_t pos, uint64_t n, uint64_t size) { return pos <= size && n <= size - pos; }

void putLE(std::string& out, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
}
}  // namespace

uint32_t crc32Of(const void* data, size_t size) {
  uLong c = ::crc32(0L, Z_NULL, 0);
  const auto* p = static_cast<const Bytef*>(data);
  while (size > 0) {
    const uInt n = uInt(std::min<size_t>(size, 1u << 30));
    c = ::crc32(c, p, n);
    p += n, size -= n;
  }
  return uint32_t(c);
}

ZipReader::ZipReader(std::string_view b, std::string file) : m_bytes(b), m_file(std::move(file)) {
  const uint64_t size = b.size();
  auto bad = [&](const std::string& what) { return InputError(m_file, "not a valid ZIP archive: " + what); };
  if (size < 22) throw bad(size == 0 ? "the file is empty" : "too short (truncated?)");
  // End of central directory: the last signature whose comment reaches exactly to the end of the file.
  uint64_t eocd = std::numeric_limits<uint64_t>::max();
  const uint64_t lowest = size > 22 + 65535 ? size - 22 - 65535 : 0;
  for (uint64_t p = size - 22 + 1; p-- > lowest;) {
    if (le(b, p, 4) == kEndSig && p + 22 + le(b, p + 20, 2) == size) {
      eocd = p;
      break;
    }
  }
  if (eocd == std::numeric_limits<uint64_t>::max()) throw bad("no end-of-central-directory record (truncated?)");
  if (le(b, eocd + 4, 2) != 0 || le(b, eocd + 6, 2) != 0) throw bad("multi-disk archives are not supported");
  uint64_t count = le(b, eocd + 10, 2), cdSize = le(b, eocd + 12, 4), cdOffset = le(b, eocd + 16, 4);
  if (count == 0xffff || cdSize == 0xffffffffu || cdOffset == 0xffffffffu) {
    // zip64: the locator sits right before the end record and points at the zip64 end record.
    if (eocd < 20 || le(b, eocd - 20, 4) != kZip64LocatorSig) throw bad("zip64 locator missing");
    const uint64_t z = le(b, eocd - 20 + 8, 8);
    if (!inside(z, 56, size) || le(b, z, 4) != kZip64EndSig) throw bad("zip64 end record out of range");
    count = le(b, z + 32, 8), cdSize = le(b, z + 40, 8), cdOffset = le(b, z + 48, 8);
  }
  if (count > kMaxEntries) throw bad("too many entries (" + std::to_string(count) + ")");
  if (!inside(cdOffset, cdSize, size)) throw bad("central directory out of range (truncated?)");
  uint64_t p = cdOffset;
  const uint64_t cdEnd = cdOffset + cdSize;
  m_entries.reserve(size_t(count));
  for (uint64_t i = 0; i < count; ++i) {
    if (!inside(p, 46, cdEnd) || le(b, p, 4) != kCentralSig) throw bad("central directory entry " + std::to_string(i) + " is corrupt");
    ZipEntry e;
    const uint64_t flags = le(b, p + 8, 2);
    e.method = uint16_t(le(b, p + 10, 2));
    e.crc32 = uint32_t(le(b, p + 16, 4));
    e.compressedSize = le(b, p + 20, 4);
    e.size = le(b, p + 24, 4);
    const uint64_t nameLen = le(b, p + 28, 2), extraLen = le(b, p + 30, 2), commentLen = le(b, p + 32, 2);
    uint64_t local = le(b, p + 42, 4);
    if (!inside(p + 46, nameLen + extraLen + commentLen, cdEnd)) throw bad("central directory entry " + std::to_string(i) + " overruns");
    e.name.assign(b.data() + p + 46, nameLen);
    if (flags & 1u) throw bad("entry '" + e.name + "' is encrypted");
    // zip64 extended information: the 64-bit values of the fields that read 0xffffffff, in this order.
    for (uint64_t x = p + 46 + nameLen, xEnd = x + extraLen; x + 4 <= xEnd;) {
      const uint64_t id = le(b, x, 2), n = le(b, x + 2, 2);
      if (!inside(x + 4, n, xEnd)) throw bad("entry '" + e.name + "' has a corrupt extra field");
      if (id == 1) {
        uint64_t q = x + 4;
        auto take = [&](uint64_t& field) {
          if (field != 0xffffffffu) return;
          if (!inside(q, 8, x + 4 + n)) throw bad("entry '" + e.name + "' has a short zip64 field");
          field = le(b, q, 8), q += 8;
        };
        take(e.size);
        take(e.compressedSize);
        take(local);
      }
      x += 4 + n;
    }
    if (e.method != 0 && e.method != 8)
      throw bad("entry '" + e.name + "' uses compression method " + std::to_string(e.method) + " (only stored and deflate)");
    if (e.method == 0 && e.compressedSize != e.size) throw bad("stored entry '" + e.name + "' has two sizes");
    if (!inside(local, 30, size) || le(b, local, 4) != kLocalSig) throw bad("entry '" + e.name + "' has no local header");
    const uint64_t lName = le(b, local + 26, 2), lExtra = le(b, local + 28, 2);
    if (!inside(local + 30, lName + lExtra, size) || std::string_view(b.data() + local + 30, lName) != e.name)
      throw bad("entry '" + e.name + "': local header does not match the central directory");
    e.dataOffset = local + 30 + lName + lExtra;
    if (!inside(e.dataOffset, e.compressedSize, size)) throw bad("entry '" + e.name + "' runs past the end of the file (truncated?)");
    if (!m_index.emplace(e.name, m_entries.size()).second) throw bad("duplicate entry '" + e.name + "'");
    m_entries.push_back(std::move(e));
    p += 46 + nameLen + extraLen + commentLen;
  }
}

const ZipEntry* ZipReader::find(const std::string& name) const {
  auto it = m_index.find(name);
  return it == m_index.end() ? nullptr : &m_entries[it->second];
}

std::string ZipReader::read(const std::string& name) const {
  const ZipEntry* e = find(name);
  if (!e) throw InputError(m_file, "archive has no entry '" + name + "'");
  return read(*e);
}

std::string ZipReader::read(const ZipEntry& e) const {
  const char* src = m_bytes.data() + e.dataOffset;
  std::string out;
  if (e.method == 0) {
    out.assign(src, e.size);
  } else {
    // A deflate stream inflates at most ~1032:1; a larger claim is a lie and must not drive the allocation.
    if (e.size / 1032 > e.compressedSize + 1)
      throw InputError(m_file, "entry '" + e.name + "' claims an impossible uncompressed size");
    out.resize(e.size);
    z_stream zs{};
    if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) throw InputError(m_file, "zlib inflateInit failed");
    uint64_t inLeft = e.compressedSize, outDone = 0;
    const Bytef* in = reinterpret_cast<const Bytef*>(src);
    int rc = Z_OK;
    while (rc == Z_OK) {
      const uInt inChunk = uInt(std::min<uint64_t>(inLeft, 1u << 30));
      const uInt outChunk = uInt(std::min<uint64_t>(e.size - outDone, 1u << 30));
      zs.next_in = const_cast<Bytef*>(in), zs.avail_in = inChunk;
      zs.next_out = reinterpret_cast<Bytef*>(out.data() + outDone), zs.avail_out = outChunk;
      rc = inflate(&zs, Z_NO_FLUSH);
      in += inChunk - zs.avail_in, inLeft -= inChunk - zs.avail_in;
      outDone += outChunk - zs.avail_out;
      if (rc == Z_OK && inChunk == zs.avail_in && outChunk == zs.avail_out) rc = Z_BUF_ERROR;  // no progress
    }
    inflateEnd(&zs);
    if (rc != Z_STREAM_END || outDone != e.size)
      throw InputError(m_file, "entry '" + e.name + "' does not inflate to its recorded size (corrupt?)");
  }
  if (crc32Of(out.data(), out.size()) != e.crc32)
    throw InputError(m_file, "entry '" + e.name + "' fails its CRC-32 check (corrupt file)");
  return out;
}

// ---- writer ----

ZipWriter::ZipWriter(const std::string& path) : m_path(path) {
  m_fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (m_fd < 0) throw InputError(path, std::string("cannot create: ") + std::strerror(errno));
}

ZipWriter::~ZipWriter() {
  if (m_fd >= 0) ::close(m_fd);
}

void ZipWriter::writeAll(const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(m_fd, p, std::min<size_t>(size, 1u << 30));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      if (err == ENOSPC || err == EDQUOT)
        throw InputError(m_path, "disk full: cannot write (" + std::string(std::strerror(err)) + ")");
      if (err == EFBIG) throw InputError(m_path, "file size limit reached: cannot write (" + std::string(std::strerror(err)) + ")");
      throw InputError(m_path, std::string("write failed: ") + std::strerror(err));
    }
    p += n, size -= size_t(n), m_offset += uint64_t(n);
  }
}

void ZipWriter::add(const std::string& name, const void* data, size_t size) {
  if (m_fd < 0) throw InputError(m_path, "archive already finished");
  if (name.empty() || name.size() > 0xffff) throw InputError(m_path, "bad entry name '" + name + "'");
  // No zip64 in the writer: 4 GiB per entry and per archive is far above any TrajDiff checkpoint.
  if (uint64_t(size) >= 0xffffffffu || m_offset + size + 30 + name.size() >= 0xffffffffu)
    throw InputError(m_path, "archive would exceed 4 GiB (not supported by this writer)");
  ZipEntry e;
  e.name = name;
  e.crc32 = crc32Of(data, size);
  e.size = e.compressedSize = size;
  std::string h;
  putLE(h, kLocalSig, 4);
  putLE(h, 20, 2);  // version needed: 2.0
  putLE(h, 0x0800, 2);  // flags: UTF-8 names
  putLE(h, 0, 2);   // stored
  putLE(h, 0, 2);   // time
  putLE(h, 0x21, 2);  // date 1980-01-01
  putLE(h, e.crc32, 4);
  putLE(h, size, 4);
  putLE(h, size, 4);
  putLE(h, name.size(), 2);
  putLE(h, 0, 2);
  h += name;
  m_localOffsets.push_back(m_offset);
  writeAll(h.data(), h.size());
  writeAll(data, size);
  m_entries.push_back(std::move(e));
}

void ZipWriter::finish() {
  if (m_fd < 0) throw InputError(m_path, "archive already finished");
  std::string cd;
  for (size_t i = 0; i < m_entries.size(); ++i) {
    const auto& e = m_entries[i];
    putLE(cd, kCentralSig, 4);
    putLE(cd, 20, 2);  // made by: 2.0, MS-DOS attributes
    putLE(cd, 20, 2);
    putLE(cd, 0x0800, 2);
    putLE(cd, 0, 2);
    putLE(cd, 0, 2);
    putLE(cd, 0x21, 2);
    putLE(cd, e.crc32, 4);
    putLE(cd, e.size, 4);
    putLE(cd, e.size, 4);
    putLE(cd, e.name.size(), 2);
    putLE(cd, 0, 2);  // extra
    putLE(cd, 0, 2);  // comment
    putLE(cd, 0, 2);  // disk
    putLE(cd, 0, 2);  // internal attributes
    putLE(cd, 0, 4);  // external attributes
    putLE(cd, m_localOffsets[i], 4);
    cd += e.name;
  }
  if (m_entries.size() >= 0xffff || m_offset + cd.size() >= 0xffffffffu)
    throw InputError(m_path, "archive would exceed the ZIP limits (65535 entries, 4 GiB)");
  std::string end;
  putLE(end, kEndSig, 4);
  putLE(end, 0, 2);
  putLE(end, 0, 2);
  putLE(end, m_entries.size(), 2);
  putLE(end, m_entries.size(), 2);
  putLE(end, cd.size(), 4);
  putLE(end, m_offset, 4);
  putLE(end, 0, 2);
  writeAll(cd.data(), cd.size());
  writeAll(end.data(), end.size());
  if (::fsync(m_fd) != 0) {
    const int err = errno;
    throw InputError(m_path, std::string(err == ENOSPC ? "disk full: " : "fsync failed: ") + std::strerror(err));
  }
  const int fd = m_fd;
  m_fd = -1;
  if (::close(fd) != 0) throw InputError(m_path, std::string("close failed: ") + std::strerror(errno));
}

}  // namespace td::engine::runtime

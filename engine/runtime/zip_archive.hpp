// A small, strict ZIP reader and writer for checkpoints: the reader parses an in-memory archive with every
// offset and length bounds-checked (stored and deflated entries, zip64 sizes, CRC-32 verified on read);
// the writer streams stored entries to a file descriptor and reports ENOSPC/EFBIG as one clear error.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace td::engine::runtime {

struct ZipEntry {
  std::string name;
  uint16_t method = 0;  // 0 stored, 8 deflate
  uint32_t crc32 = 0;
  uint64_t compressedSize = 0, size = 0;
  uint64_t dataOffset = 0;  // of the (compressed) data in the archive
};

class ZipReader {
 public:
  // Parses the central directory of `bytes` (which must outlive the reader). Throws InputError(`file`, …)
  // for anything that is not a well-formed, unencrypted ZIP.
  ZipReader(std::string_view bytes, std::string file);
  const std::vector<ZipEntry>& entries() const { return m_entries; }
  const ZipEntry* find(const std::string& name) const;
  // The entry's bytes, inflated if needed, CRC-32 checked. Throws InputError naming the file and entry.
  std::string read(const ZipEntry& e) const;
  std::string read(const std::string& name) const;
  const std::string& file() const { return m_file; }

 private:
  std::string_view m_bytes;
  std::string m_file;
  std::vector<ZipEntry> m_entries;
  std::map<std::string, size_t> m_index;
};

class ZipWriter {
 public:
  // Creates `path` (O_EXCL: it must not exist). Throws InputError naming it.
  explicit ZipWriter(const std::string& path);
  ~ZipWriter();  // closes (never throws); an unfinished archive is left for the caller to remove
  ZipWriter(const ZipWriter&) = delete;
  ZipWriter& operator=(const ZipWriter&) = delete;
  // Appends one stored entry. Throws InputError (disk full, file too large, I/O error) naming the file.
  void add(const std::string& name, const void* data, size_t size);
  void add(const std::string& name, const std::string& data) { add(name, data.data(), data.size()); }
  // Writes the central directory, fsyncs and closes. Throws like add().
  void finish();

 private:
  void writeAll(const void* data, size_t size);
  std::string m_path;
  int m_fd = -1;
  uint64_t m_offset = 0;
  std::vector<ZipEntry> m_entries;
  std::vector<uint64_t> m_localOffsets;
};

uint32_t crc32Of(const void* data, size_t size);

}  // namespace td::engine::runtime

// Pickle opcode walker (protocols 2-4) that finds and removes the top-level BUILD state, and the
// state_dict reader as a LibTorch GenericDict.
#include "engine/runtime/pickle_fix.hpp"

#include <cstring>
#include <string_view>

#include "engine/core/error.hpp"
#include "engine/runtime/checkpoint.hpp"

namespace td::engine::runtime {

namespace {
uint64_t readLE(const std::string& s, size_t pos, int n) {
  if (pos + n > s.size()) throw Error("pickle: truncated");
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(s[pos + i])) << (8 * i);
  return v;
}
// Skips a length-prefixed argument: the n-byte length at `pos`, then that many bytes, all inside `s`.
size_t skipCounted(const std::string& s, size_t pos, int n) {
  const uint64_t len = readLE(s, pos, n);
  if (len > s.size() - pos - size_t(n)) throw Error("pickle: argument of " + std::to_string(len) + " bytes runs past the end");
  return pos + size_t(n) + size_t(len);
}
size_t skipFixed(const std::string& s, size_t pos, size_t n) {
  if (n > s.size() - pos) throw Error("pickle: truncated");
  return pos + n;
}
size_t skipLine(const std::string& s, size_t pos) {
  size_t e = s.find('\n', pos);
  if (e == std::string::npos) throw Error("pickle: truncated text argument");
  return e + 1;
}
}  // namespace

static long popMark(std::vector<long>& marks) {
  if (marks.empty()) throw Error("pickle: malformed (no MARK for a mark-consuming opcode)");
  const long d = marks.back();
  marks.pop_back();
  return d;
}

std::string stripTopLevelBuild(const std::string& p) {
  std::vector<long> marks;
  long depth = 0;
  size_t pos = 0, lastTop = std::string::npos, buildPos = std::string::npos;
  bool seenTopObject = false;
  while (pos < p.size()) {
    const size_t start = pos;
    const char op = p[pos++];
    if (seenTopObject && depth == 1 && marks.empty() && op != '.') lastTop = start;  // not STOP: BUILD leaves depth 1
    switch (op) {
      case '\x80': pos = skipFixed(p, pos, 1); break;                      // PROTO
      case '\x95': pos = skipFixed(p, pos, 8); break;                      // FRAME
      case '(': marks.push_back(depth); break;           // MARK
      case '.':                                          // STOP
        if (buildPos != std::string::npos && lastTop != std::string::npos && lastTop < buildPos) {
          // The state pushed for the final BUILD starts at the last point where only the top-level
          // object was on the stack.
          return p.substr(0, lastTop) + ".";
        }
        return p;
      case '0': depth -= 1; break;  // POP
      case '1': depth = popMark(marks); break;  // POP_MARK
      case '2': depth += 1; break;  // DUP
      case 'J': pos = skipFixed(p, pos, 4); depth += 1; break;  // BININT
      case 'K': pos = skipFixed(p, pos, 1); depth += 1; break;  // BININT1
      case 'M': pos = skipFixed(p, pos, 2); depth += 1; break;  // BININT2
      case '\x8a': pos = skipCounted(p, pos, 1); depth += 1; break;  // LONG1
      case '\x8b': pos = skipCounted(p, pos, 4); depth += 1; break;  // LONG4
      case 'G': pos = skipFixed(p, pos, 8); depth += 1; break;                          // BINFLOAT
      case 'N': case '\x88': case '\x89': case '}': case ']': case ')': depth += 1; break;
      case 'X': case 'T': case 'B': pos = skipCounted(p, pos, 4); depth += 1; break;  // BINUNICODE/BINSTRING/BINBYTES
      case '\x8c': case 'U': case 'C': pos = skipCounted(p, pos, 1); depth += 1; break;  // SHORT_*
      case '\x8d': case '\x8e': pos = skipCounted(p, pos, 8); depth += 1; break;  // BINUNICODE8 / BINBYTES8
      case 'I': case 'L': case 'F': case 'S': case 'V': pos = skipLine(p, pos); depth += 1; break;
      case 'c': pos = skipLine(p, skipLine(p, pos)); depth += 1; break;  // GLOBAL
      case 'q': pos = skipFixed(p, pos, 1); break;   // BINPUT
      case 'r': pos = skipFixed(p, pos, 4); break;   // LONG_BINPUT
      case '\x94': break;          // MEMOIZE
      case 'p': pos = skipLine(p, pos); break;  // PUT
      case 'h': pos = skipFixed(p, pos, 1); depth += 1; break;    // BINGET
      case 'j': pos = skipFixed(p, pos, 4); depth += 1; break;    // LONG_BINGET
      case 'g': pos = skipLine(p, pos); depth += 1; break;  // GET
      case 'Q': break;                          // BINPERSID: pop id, push object
      case 'R': depth -= 1; seenTopObject = seenTopObject || depth == 1; break;  // REDUCE
      case '\x81': depth -= 1; seenTopObject = seenTopObject || depth == 1; break;  // NEWOBJ
      case 'b': depth -= 1; buildPos = start; break;  // BUILD
      case 't': case 'l': case 'd':  // TUPLE, LIST, DICT
        depth = popMark(marks) + 1;
        break;
      case '\x85': break;            // TUPLE1
      case '\x86': depth -= 1; break;  // TUPLE2
      case '\x87': depth -= 2; break;  // TUPLE3
      case 'a': depth -= 1; break;     // APPEND
      case 'e': case 'u':              // APPENDS, SETITEMS
        depth = popMark(marks);
        break;
      case 's': depth -= 2; break;  // SETITEM
      default:
        throw Error("pickle: unsupported opcode 0x" + std::to_string(int(uint8_t(op))));
    }
    if (depth < 0) throw Error("pickle: malformed stack");
  }
  throw Error("pickle: no STOP opcode (truncated)");
}

c10::IValue loadTorchSavedDict(const std::vector<char>& zip) {
  const auto tensors = readTorchSaveTensors(std::string_view(zip.data(), zip.size()), "torch.save");
  c10::impl::GenericDict d(c10::StringType::get(), c10::TensorType::get());
  for (const auto& [name, t] : tensors) d.insert(name, t);
  return d;
}

}  // namespace td::engine::runtime

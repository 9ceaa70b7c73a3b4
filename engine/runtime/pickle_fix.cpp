// Pickle opcode walker (protocols 2-4) that finds and removes the top-level BUILD state.
#include "engine/runtime/pickle_fix.hpp"

#include <caffe2/serialize/inline_container.h>
#include <torch/serialize.h>

#include <cstring>
#include <sstream>

#include "engine/core/error.hpp"

namespace td::engine::runtime {

namespace {
uint64_t readLE(const std::string& s, size_t pos, int n) {
  if (pos + n > s.size()) throw Error("pickle: truncated");
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(s[pos + i])) << (8 * i);
  return v;
}
size_t skipLine(const std::string& s, size_t pos) {
  size_t e = s.find('\n', pos);
  if (e == std::string::npos) throw Error("pickle: truncated text argument");
  return e + 1;
}
}  // namespace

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
      case '\x80': pos += 1; break;                      // PROTO
      case '\x95': pos += 8; break;                      // FRAME
      case '(': marks.push_back(depth); break;           // MARK
      case '.':                                          // STOP
        if (buildPos != std::string::npos && lastTop != std::string::npos && lastTop < buildPos) {
          // The state pushed for the final BUILD starts at the last point where only the top-level
          // object was on the stack.
          return p.substr(0, lastTop) + ".";
        }
        return p;
      case '0': depth -= 1; break;  // POP
      case '1': depth = marks.back(); marks.pop_back(); break;  // POP_MARK
      case '2': depth += 1; break;  // DUP
      case 'J': pos += 4; depth += 1; break;  // BININT
      case 'K': pos += 1; depth += 1; break;  // BININT1
      case 'M': pos += 2; depth += 1; break;  // BININT2
      case '\x8a': pos += 1 + readLE(p, pos, 1); depth += 1; break;  // LONG1
      case '\x8b': pos += 4 + readLE(p, pos, 4); depth += 1; break;  // LONG4
      case 'G': pos += 8; depth += 1; break;                          // BINFLOAT
      case 'N': case '\x88': case '\x89': case '}': case ']': case ')': depth += 1; break;
      case 'X': case 'T': case 'B': pos += 4 + readLE(p, pos, 4); depth += 1; break;  // BINUNICODE/BINSTRING/BINBYTES
      case '\x8c': case 'U': case 'C': pos += 1 + readLE(p, pos, 1); depth += 1; break;  // SHORT_*
      case '\x8d': case '\x8e': pos += 8 + readLE(p, pos, 8); depth += 1; break;  // BINUNICODE8 / BINBYTES8
      case 'I': case 'L': case 'F': case 'S': case 'V': pos = skipLine(p, pos); depth += 1; break;
      case 'c': pos = skipLine(p, skipLine(p, pos)); depth += 1; break;  // GLOBAL
      case 'q': pos += 1; break;   // BINPUT
      case 'r': pos += 4; break;   // LONG_BINPUT
      case '\x94': break;          // MEMOIZE
      case 'p': pos = skipLine(p, pos); break;  // PUT
      case 'h': pos += 1; depth += 1; break;    // BINGET
      case 'j': pos += 4; depth += 1; break;    // LONG_BINGET
      case 'g': pos = skipLine(p, pos); depth += 1; break;  // GET
      case 'Q': break;                          // BINPERSID: pop id, push object
      case 'R': depth -= 1; seenTopObject = seenTopObject || depth == 1; break;  // REDUCE
      case '\x81': depth -= 1; seenTopObject = seenTopObject || depth == 1; break;  // NEWOBJ
      case 'b': depth -= 1; buildPos = start; break;  // BUILD
      case 't': case 'l': case 'd':  // TUPLE, LIST, DICT
        depth = marks.back() + 1;
        marks.pop_back();
        break;
      case '\x85': break;            // TUPLE1
      case '\x86': depth -= 1; break;  // TUPLE2
      case '\x87': depth -= 2; break;  // TUPLE3
      case 'a': depth -= 1; break;     // APPEND
      case 'e': case 'u':              // APPENDS, SETITEMS
        depth = marks.back();
        marks.pop_back();
        break;
      case 's': depth -= 2; break;  // SETITEM
      default:
        throw Error("pickle: unsupported opcode 0x" + std::to_string(int(uint8_t(op))));
    }
    if (depth < 0) throw Error("pickle: malformed stack");
  }
  throw Error("pickle: no STOP opcode (truncated)");
}

// LibTorch's unpickler builds collections.OrderedDict() as None (it expects one only as a tensor's
// backward_hooks) and knows no POP. So the top-level `GLOBAL OrderedDict, BINPUT 0, EMPTY_TUPLE, REDUCE`
// becomes `GLOBAL OrderedDict, BINPUT 0, NONE, EMPTY_DICT` (same length; the memoised global stays for
// the hooks), and the pickle ends with TUPLE3 so the stack holds one (global, None, dict) tuple.
// Returns false (pickle unchanged) when the pickle does not start with an OrderedDict.
static bool plainTopLevelDict(std::string& p) {
  const std::string g = "ccollections\nOrderedDict\n";
  size_t pos = (!p.empty() && p[0] == '\x80') ? 2 : 0;
  if (p.compare(pos, g.size(), g) != 0) return false;
  pos += g.size();
  if (pos < p.size() && p[pos] == 'q') pos += 2;
  else if (pos < p.size() && p[pos] == 'r') pos += 5;
  else if (pos < p.size() && p[pos] == '\x94') pos += 1;
  if (p.compare(pos, 2, ")R") != 0 || p.empty() || p.back() != '.') return false;
  p[pos] = 'N', p[pos + 1] = '}';
  p.insert(p.size() - 1, 1, '\x87');
  return true;
}

c10::IValue loadTorchSavedDict(const std::vector<char>& zip) {
  try {
    auto v = torch::pickle_load(zip);
    if (v.isGenericDict()) return v;
  } catch (const c10::Error&) {
    // fall through to the OrderedDict route below
  }
  // Re-pack the zip with data.pkl stripped of its trailing BUILD, then unpickle that.
  std::string in(zip.begin(), zip.end());
  std::istringstream is(in);
  caffe2::serialize::PyTorchStreamReader reader(&is);
  std::string out;
  bool wrapped = false;
  {
    caffe2::serialize::PyTorchStreamWriter writer([&](const void* d, size_t n) {
      out.append(static_cast<const char*>(d), n);
      return n;
    });
    for (const auto& name : reader.getAllRecords()) {
      if (name == "version" || name == ".data/version") continue;  // the writer adds its own
      auto rec = reader.getRecord(name);
      const char* ptr = static_cast<const char*>(std::get<0>(rec).get());
      std::string bytes(ptr, std::get<1>(rec));
      if (name == "data.pkl") {
        bytes = stripTopLevelBuild(bytes);
        wrapped = plainTopLevelDict(bytes);
      }
      writer.writeRecord(name, bytes.data(), bytes.size());
    }
    writer.writeEndOfFile();
  }
  auto v = torch::pickle_load(std::vector<char>(out.begin(), out.end()));
  if (wrapped && v.isTuple() && v.toTupleRef().elements().size() == 3) return v.toTupleRef().elements()[2];
  return v;
}

}  // namespace td::engine::runtime

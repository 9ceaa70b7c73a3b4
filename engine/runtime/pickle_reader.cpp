// Restricted unpickler: a stack machine over the pickle opcodes PyTorch emits, producing passive values.
// Reference for the opcode semantics: CPython Lib/pickletools.py. Never imports or calls anything.
#include "engine/runtime/pickle_reader.hpp"

#include <cstring>
#include <unordered_map>

#include "engine/core/error.hpp"

namespace td::engine::runtime::pickle {

namespace {
struct StorageType {
  const char* global;
  const char* dtype;
  int size;
};
constexpr StorageType kStorages[] = {
    {"torch.FloatStorage", "float32", 4},   {"torch.DoubleStorage", "float64", 8}, {"torch.HalfStorage", "float16", 2},
    {"torch.BFloat16Storage", "bfloat16", 2}, {"torch.LongStorage", "int64", 8},   {"torch.IntStorage", "int32", 4},
    {"torch.ShortStorage", "int16", 2},     {"torch.CharStorage", "int8", 1},      {"torch.ByteStorage", "uint8", 1},
    {"torch.BoolStorage", "bool", 1},
};
const StorageType* storageType(const std::string& global) {
  for (const auto& s : kStorages)
    if (global == s.global) return &s;
  return nullptr;
}
constexpr const char* kRebuildTensor = "torch._utils._rebuild_tensor_v2";
constexpr const char* kRebuildParameter = "torch._utils._rebuild_parameter";
constexpr const char* kOrderedDict = "collections.OrderedDict";

class Machine {
 public:
  Machine(std::string_view p, const Options& o) : m_p(p), m_opt(o) {}

  Document run() {
    while (m_pos < m_p.size()) {
      m_op = m_pos;
      const uint8_t op = uint8_t(m_p[m_pos++]);
      if (step(op)) {
        if (m_stack.empty()) fail("STOP with an empty stack");
        m_doc.root = m_stack.back();
        return std::move(m_doc);
      }
    }
    throw Error("pickle: no STOP opcode (truncated)");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error("pickle: " + what + " (opcode at byte " + std::to_string(m_op) + ")");
  }
  std::string_view take(uint64_t n) {
    if (n > m_p.size() - m_pos) fail("argument of " + std::to_string(n) + " bytes runs past the end (truncated?)");
    auto v = m_p.substr(m_pos, size_t(n));
    m_pos += size_t(n);
    return v;
  }
  uint64_t le(int n) {
    auto b = take(uint64_t(n));
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(b[size_t(i)])) << (8 * i);
    return v;
  }
  std::string line() {
    const size_t e = m_p.find('\n', m_pos);
    if (e == std::string_view::npos) fail("text argument without a newline (truncated?)");
    std::string s(m_p.substr(m_pos, e - m_pos));
    m_pos = e + 1;
    return s;
  }
  uint32_t make(Value v) {
    if (m_doc.values.size() >= 0xfffffff0u) fail("too many values");
    m_doc.values.push_back(std::move(v));
    return uint32_t(m_doc.values.size() - 1);
  }
  void push(uint32_t v) { m_stack.push_back(v); }
  void pushNew(Value v) { push(make(std::move(v))); }
  uint32_t pop() {
    if (m_stack.size() <= (m_marks.empty() ? 0 : m_marks.back())) fail("stack underflow");
    const uint32_t v = m_stack.back();
    m_stack.pop_back();
    return v;
  }
  uint32_t top() {
    if (m_stack.size() <= (m_marks.empty() ? 0 : m_marks.back())) fail("stack underflow");
    return m_stack.back();
  }
  // Items above the last MARK, which is removed.
  std::vector<uint32_t> popMark() {
    if (m_marks.empty()) fail("no MARK on the stack");
    const size_t m = m_marks.back();
    m_marks.pop_back();
    std::vector<uint32_t> items(m_stack.begin() + long(m), m_stack.end());
    m_stack.resize(m);
    return items;
  }
  Value& val(uint32_t i) { return m_doc.values[i]; }
  void memoPut(uint64_t key) { m_memo[key] = top(); }
  void memoGet(uint64_t key) {
    auto it = m_memo.find(key);
    if (it == m_memo.end()) fail("memo key " + std::to_string(key) + " was never stored");
    push(it->second);
  }
  void str(Kind k, uint64_t n) {
    Value v;
    v.kind = k;
    v.s = std::string(take(n));
    pushNew(std::move(v));
  }
  void integer(int64_t x) {
    Value v;
    v.kind = Kind::Int;
    v.i = x;
    pushNew(std::move(v));
  }
  void global(const std::string& module, const std::string& name) {
    const std::string full = module + "." + name;
    const bool torchScript = m_opt.allowTorchScriptObjects && (module == "__torch__" || module.rfind("__torch__.", 0) == 0);
    if (full != kRebuildTensor && full != kRebuildParameter && full != kOrderedDict && !storageType(full) && !torchScript)
      fail("refusing global '" + full + "': only tensor data may be loaded (no code is run from files)");
    Value v;
    v.kind = Kind::Global;
    v.s = full;
    pushNew(std::move(v));
  }
  void append(uint32_t list, const std::vector<uint32_t>& items) {
    if (val(list).kind != Kind::List) fail("APPEND to a non-list");
    auto& dst = val(list).items;
    dst.insert(dst.end(), items.begin(), items.end());
  }
  void setItems(uint32_t dict, const std::vector<uint32_t>& kv) {
    if (val(dict).kind != Kind::Dict) fail("SETITEM on a non-dict");
    if (kv.size() % 2) fail("SETITEMS with an odd number of items");
    auto& dst = val(dict).items;
    dst.insert(dst.end(), kv.begin(), kv.end());
  }
  int64_t asInt(uint32_t i, const char* what) {
    const Value& v = val(i);
    if (v.kind != Kind::Int && v.kind != Kind::Bool) fail(std::string(what) + " must be an integer");
    return v.i;
  }
  std::vector<int64_t> intTuple(uint32_t i, const char* what) {
    const Value& v = val(i);
    if (v.kind != Kind::Tuple && v.kind != Kind::List) fail(std::string(what) + " must be a tuple of integers");
    std::vector<int64_t> out;
    for (uint32_t e : v.items) out.push_back(asInt(e, what));
    return out;
  }
  void reduce() {
    const uint32_t args = pop(), fn = pop();
    if (val(fn).kind != Kind::Global) fail("REDUCE of something that is not an allowed global");
    if (val(args).kind != Kind::Tuple) fail("REDUCE arguments are not a tuple");
    const std::string name = val(fn).s;
    const std::vector<uint32_t> a = val(args).items;
    if (name == kOrderedDict) {
      if (!a.empty()) fail("OrderedDict with constructor arguments");
      Value d;
      d.kind = Kind::Dict;
      pushNew(std::move(d));
    } else if (name == kRebuildTensor) {
      // (storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
      if (a.size() != 6 && a.size() != 7) fail("_rebuild_tensor_v2 needs 6 or 7 arguments");
      if (val(a[0]).kind != Kind::Storage) fail("_rebuild_tensor_v2 without a storage");
      Value t;
      t.kind = Kind::Tensor;
      t.items = {a[0]};
      const auto sizes = intTuple(a[2], "tensor size"), strides = intTuple(a[3], "tensor stride");
      if (sizes.size() != strides.size()) fail("tensor size and stride differ in length");
      if (sizes.size() > 16) fail("tensor with more than 16 dimensions");
      t.ints.push_back(asInt(a[1], "storage offset"));
      t.ints.insert(t.ints.end(), sizes.begin(), sizes.end());
      t.ints.insert(t.ints.end(), strides.begin(), strides.end());
      pushNew(std::move(t));
    } else if (name == kRebuildParameter) {
      if (a.size() != 3 || val(a[0]).kind != Kind::Tensor) fail("_rebuild_parameter needs (tensor, requires_grad, hooks)");
      push(a[0]);
    } else {
      fail("refusing to call '" + name + "'");
    }
  }
  void newObj() {
    const uint32_t args = pop(), cls = pop();
    if (val(cls).kind != Kind::Global || val(cls).s.rfind("__torch__", 0) != 0)
      fail("NEWOBJ of something that is not a TorchScript module class");
    if (val(args).kind != Kind::Tuple || !val(args).items.empty()) fail("NEWOBJ with constructor arguments");
    Value o;
    o.kind = Kind::Object;
    o.s = val(cls).s;
    pushNew(std::move(o));
  }
  void build() {
    const uint32_t state = pop(), target = top();
    Value& t = val(target);
    if (t.kind == Kind::Object) {
      if (!t.items.empty()) fail("BUILD of an object twice");
      if (val(state).kind != Kind::Dict) fail("object state is not a dict (a custom __setstate__ is not allowed)");
      t.items = {state};
    } else if (t.kind == Kind::Dict) {
      // torch.save(model.state_dict()): the OrderedDict's __dict__ ({'_metadata': …}); not needed.
      if (val(state).kind != Kind::Dict && val(state).kind != Kind::None) fail("dict state is not a dict");
    } else {
      fail("BUILD is allowed on module objects and dicts only");
    }
  }
  void persistentId() {
    const uint32_t pid = pop();
    const Value& t = val(pid);
    // ('storage', torch.FloatStorage, key, location, numel)
    if (t.kind != Kind::Tuple || t.items.size() != 5 || val(t.items[0]).kind != Kind::Str || val(t.items[0]).s != "storage")
      fail("persistent id is not a ('storage', type, key, location, numel) tuple");
    const Value& type = val(t.items[1]);
    const StorageType* st = type.kind == Kind::Global ? storageType(type.s) : nullptr;
    if (!st) fail("persistent id names no known storage type");
    if (val(t.items[2]).kind != Kind::Str || val(t.items[3]).kind != Kind::Str) fail("storage key/location are not strings");
    Value s;
    s.kind = Kind::Storage;
    s.dtype = st->dtype;
    s.s = val(t.items[2]).s;
    s.i = asInt(t.items[4], "storage size");
    if (s.i < 0) fail("negative storage size");
    auto it = m_storages.find(s.s);
    if (it != m_storages.end()) {  // one storage shared by several tensors
      if (val(it->second).dtype != s.dtype || val(it->second).i != s.i) fail("storage '" + s.s + "' declared twice differently");
      push(it->second);
      return;
    }
    const std::string key = s.s;
    pushNew(std::move(s));
    m_storages[key] = m_stack.back();
  }

  // Executes one opcode; true at STOP.
  bool step(uint8_t op) {
    switch (op) {
      case 0x80: le(1); break;               // PROTO
      case 0x95: le(8); break;               // FRAME (a hint only)
      case '.': return true;                 // STOP
      case '(': m_marks.push_back(m_stack.size()); break;  // MARK
      case '0': pop(); break;                // POP
      case '1': popMark(); break;            // POP_MARK
      case '2': push(top()); break;          // DUP
      case 'N': pushNew(Value{}); break;     // NONE
      case 0x88: case 0x89: {                // NEWTRUE / NEWFALSE
        Value v;
        v.kind = Kind::Bool;
        v.i = op == 0x88;
        pushNew(std::move(v));
        break;
      }
      case 'J': integer(int32_t(uint32_t(le(4)))); break;  // BININT
      case 'K': integer(int64_t(le(1))); break;            // BININT1
      case 'M': integer(int64_t(le(2))); break;            // BININT2
      case 0x8a: {                                         // LONG1: n-byte two's complement
        const uint64_t n = le(1);
        if (n > 8) fail("integer wider than 64 bits");
        uint64_t v = n ? le(int(n)) : 0;
        if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1) v |= ~uint64_t(0) << (8 * n);
        integer(int64_t(v));
        break;
      }
      case 'G': {  // BINFLOAT: big-endian IEEE double
        auto b = take(8);
        uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | uint8_t(b[size_t(i)]);
        Value v;
        v.kind = Kind::Float;
        std::memcpy(&v.f, &bits, 8);
        pushNew(std::move(v));
        break;
      }
      case 0x8c: str(Kind::Str, le(1)); break;    // SHORT_BINUNICODE
      case 'X': str(Kind::Str, le(4)); break;     // BINUNICODE
      case 0x8d: str(Kind::Str, le(8)); break;    // BINUNICODE8
      case 'U': str(Kind::Str, le(1)); break;     // SHORT_BINSTRING
      case 'T': str(Kind::Str, le(4)); break;     // BINSTRING
      case 'C': str(Kind::Bytes, le(1)); break;   // SHORT_BINBYTES
      case 'B': str(Kind::Bytes, le(4)); break;   // BINBYTES
      case 0x8e: str(Kind::Bytes, le(8)); break;  // BINBYTES8
      case ')': case ']': case '}': {             // EMPTY_TUPLE / EMPTY_LIST / EMPTY_DICT
        Value v;
        v.kind = op == ')' ? Kind::Tuple : op == ']' ? Kind::List : Kind::Dict;
        pushNew(std::move(v));
        break;
      }
      case 't': case 'l': case 'd': {  // TUPLE / LIST / DICT from MARK
        Value v;
        v.kind = op == 't' ? Kind::Tuple : op == 'l' ? Kind::List : Kind::Dict;
        v.items = popMark();
        if (op == 'd' && v.items.size() % 2) fail("DICT with an odd number of items");
        pushNew(std::move(v));
        break;
      }
      case 0x85: case 0x86: case 0x87: {  // TUPLE1 / TUPLE2 / TUPLE3
        Value v;
        v.kind = Kind::Tuple;
        v.items.resize(size_t(op - 0x84));
        for (size_t i = v.items.size(); i-- > 0;) v.items[i] = pop();
        pushNew(std::move(v));
        break;
      }
      case 'a': {  // APPEND
        const uint32_t x = pop();
        append(top(), {x});
        break;
      }
      case 'e': {  // APPENDS
        auto items = popMark();
        append(top(), items);
        break;
      }
      case 's': {  // SETITEM
        const uint32_t v = pop(), k = pop();
        setItems(top(), {k, v});
        break;
      }
      case 'u': {  // SETITEMS
        auto kv = popMark();
        setItems(top(), kv);
        break;
      }
      case 'q': memoPut(le(1)); break;   // BINPUT
      case 'r': memoPut(le(4)); break;   // LONG_BINPUT
      case 0x94: memoPut(m_memo.size()); break;  // MEMOIZE
      case 'h': memoGet(le(1)); break;   // BINGET
      case 'j': memoGet(le(4)); break;   // LONG_BINGET
      case 'c': {  // GLOBAL "module\nname\n"
        const std::string module = line();
        global(module, line());
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        const uint32_t n = pop(), m = pop();
        if (val(n).kind != Kind::Str || val(m).kind != Kind::Str) fail("STACK_GLOBAL needs two strings");
        const std::string module = val(m).s, name = val(n).s;
        global(module, name);
        break;
      }
      case 'R': reduce(); break;
      case 0x81: newObj(); break;  // NEWOBJ
      case 'b': build(); break;    // BUILD
      case 'Q': persistentId(); break;  // BINPERSID
      default: {
        static const char* hex = "0123456789abcdef";
        fail(std::string("unsupported opcode 0x") + hex[op >> 4] + hex[op & 15]);
      }
    }
    return false;
  }

  std::string_view m_p;
  Options m_opt;
  size_t m_pos = 0, m_op = 0;
  Document m_doc;
  std::vector<uint32_t> m_stack;
  std::vector<size_t> m_marks;
  std::unordered_map<uint64_t, uint32_t> m_memo;
  std::unordered_map<std::string, uint32_t> m_storages;
};
}  // namespace

const Value* Document::get(const Value& dictOrObject, const std::string& key) const {
  const Value* d = &dictOrObject;
  if (d->kind == Kind::Object) {
    if (d->items.empty()) return nullptr;
    d = &at(d->items[0]);
  }
  if (d->kind != Kind::Dict) return nullptr;
  const Value* found = nullptr;
  for (size_t i = 0; i + 1 < d->items.size(); i += 2) {
    const Value& k = at(d->items[i]);
    if (k.kind == Kind::Str && k.s == key) found = &at(d->items[i + 1]);  // the last one wins, as in Python
  }
  return found;
}

Document parse(std::string_view pickle, const Options& opt) { return Machine(pickle, opt).run(); }

int dtypeSize(const std::string& dtype) {
  for (const auto& s : kStorages)
    if (dtype == s.dtype) return s.size;
  return 0;
}

}  // namespace td::engine::runtime::pickle

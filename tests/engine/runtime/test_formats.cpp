// The file-format pieces under the checkpoint reader: CRC-32 and SHA-256 against published vectors,
// the ZIP reader (ours and Python's zipfile output, deflate included) and its refusals, the restricted
// unpickler's refusals, and stripTopLevelBuild on the malformed pickles of issue 16.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/runtime/pickle_fix.hpp"
#include "engine/runtime/pickle_reader.hpp"
#include "engine/runtime/sha256.hpp"
#include "engine/runtime/zip_archive.hpp"

namespace fs = std::filesystem;
using namespace td::engine;
using namespace std::string_literals;

namespace {
std::string tmpPath(const std::string& name) {
  auto d = fs::path(TD_BINARY_DIR) / "test_out" / "formats";
  fs::create_directories(d);
  return (d / name).string();
}
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Sha256, KnownVectors) {
  // FIPS 180-2 appendix B.1/B.2 and the empty string.
  EXPECT_EQ(runtime::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(runtime::sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(runtime::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(runtime::sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Zip, Crc32KnownVector) {
  EXPECT_EQ(runtime::crc32Of("123456789", 9), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
  EXPECT_EQ(runtime::crc32Of("", 0), 0u);
}

TEST(Zip, WriterRoundTripAndRefusals) {
  const auto path = tmpPath("a.zip");
  fs::remove(path);
  {
    runtime::ZipWriter w(path);
    w.add("hello.txt", "hello world\n");
    w.add("empty", "");
    w.add("bin/x", std::string("\0\1\2\3"s));
    w.finish();
  }
  EXPECT_THROW(runtime::ZipWriter again(path), InputError);  // never overwrites
  const std::string bytes = readFile(path);
  runtime::ZipReader r(bytes, path);
  ASSERT_EQ(r.entries().size(), 3u);
  EXPECT_EQ(r.read("hello.txt"), "hello world\n");
  EXPECT_EQ(r.read("empty"), "");
  EXPECT_EQ(r.read("bin/x"), "\0\1\2\3"s);
  EXPECT_EQ(r.find("nope"), nullptr);
  EXPECT_THROW(r.read("nope"), InputError);
  // Every prefix of the file is refused cleanly, never read out of bounds.
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut = bytes.substr(0, n);
    EXPECT_THROW(
        {
          runtime::ZipReader c(cut, "cut.zip");
          for (const auto& e : c.entries()) c.read(e);
        },
        InputError)
        << n;
  }
  // A flipped data byte fails the entry's CRC-32.
  std::string flipped = bytes;
  flipped[size_t(r.find("hello.txt")->dataOffset)] ^= 1;
  runtime::ZipReader f(flipped, "flipped.zip");
  EXPECT_NE(errorOf([&] { f.read("hello.txt"); }).find("CRC-32"), std::string::npos);
}

TEST(Zip, ReadsPythonZipfileIncludingDeflate) {
#ifndef TD_PYTHON
  GTEST_SKIP() << "no Python";
#else
  const auto path = tmpPath("py.zip");
  fs::remove(path);
  const std::string cmd = std::string(TD_PYTHON) +
                          " -c \"import zipfile,sys; z=zipfile.ZipFile(sys.argv[1],'w'); "
                          "z.writestr('s.txt', 'stored'*100); "
                          "z.writestr(zipfile.ZipInfo('d.txt'), 'deflated'*1000, compress_type=zipfile.ZIP_DEFLATED); "
                          "z.close()\" " + path;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string bytes = readFile(path);
  runtime::ZipReader r(bytes, path);
  std::string s, d;
  for (int i = 0; i < 100; ++i) s += "stored";
  for (int i = 0; i < 1000; ++i) d += "deflated";
  EXPECT_EQ(r.read("s.txt"), s);
  EXPECT_EQ(r.find("d.txt")->method, 8);
  EXPECT_EQ(r.read("d.txt"), d);
#endif
}

TEST(Pickle, RefusesEverythingButTensorData) {
  auto refuse = [](const std::string& p, const std::string& why) {
    const std::string m = errorOf([&] { runtime::pickle::parse(p); });
    EXPECT_NE(m.find(why), std::string::npos) << "got: " << m;
  };
  // GLOBAL posix system + REDUCE: refused at the GLOBAL, before anything could be called.
  refuse("\x80\x02" "cposix\nsystem\nq\x00X\x02\x00\x00\x00lsq\x01\x85q\x02Rq\x03."s, "refusing global 'posix.system'");
  refuse("\x80\x02" "cbuiltins\neval\n."s, "refusing global 'builtins.eval'");
  // protocol 4 STACK_GLOBAL form.
  refuse("\x80\x04\x8c\x02os\x94\x8c\x06system\x94\x93."s, "refusing global 'os.system'");
  // An allowed global used as something else: OrderedDict with arguments, NEWOBJ without TorchScript objects.
  refuse("\x80\x02" "ccollections\nOrderedDict\n]\x85R."s, "OrderedDict with constructor arguments");
  refuse("\x80\x02" "c__torch__\nModule\n)\x81."s, "refusing global '__torch__.Module'");
  // BUILD with a non-dict state: what a custom __setstate__ would receive.
  runtime::pickle::Options ts;
  ts.allowTorchScriptObjects = true;
  EXPECT_NE(errorOf([&] { runtime::pickle::parse("\x80\x02" "c__torch__\nEvil\n)\x81K\x01\x85" "b."s, ts); })
                .find("custom __setstate__"),
            std::string::npos);
  // Malformed: empty-mark TUPLE, stack underflow, truncation, huge lengths, unknown opcodes.
  refuse("\x80\x02t."s, "no MARK");
  refuse("\x80\x02" "0."s, "stack underflow");
  refuse("\x80\x02" "a."s, "stack underflow");
  refuse("\x80\x02}"s, "no STOP");
  refuse("\x80\x02\x8d\xff\xff\xff\xff\xff\xff\xff\xff."s, "runs past the end");
  refuse("\x80\x02X\xff\xff\xff\x7f."s, "runs past the end");
  refuse("\x80\x02h\x05."s, "never stored");
  refuse(std::string("\x80\x02\xff.", 4), "unsupported opcode 0xff");
}

TEST(Pickle, ReadsATensorDict) {
  // {'w': _rebuild_tensor_v2(('storage', FloatStorage, '0', 'cpu', 6), 1, (2, 2), (2, 1), False, OrderedDict())}
  const std::string p =
      "\x80\x02}(X\x01\x00\x00\x00w" "ctorch._utils\n_rebuild_tensor_v2\n"
      "((X\x07\x00\x00\x00storage" "ctorch\nFloatStorage\n" "X\x01\x00\x00\x00" "0" "X\x03\x00\x00\x00" "cpu" "K\x06tQ"
      "K\x01K\x02K\x02\x86K\x02K\x01\x86\x89" "ccollections\nOrderedDict\n)Rt" "Ru."s;
  auto doc = runtime::pickle::parse(p);
  const auto& root = doc.rootValue();
  ASSERT_EQ(root.kind, runtime::pickle::Kind::Dict);
  const auto* w = doc.get(root, "w");
  ASSERT_NE(w, nullptr);
  ASSERT_EQ(w->kind, runtime::pickle::Kind::Tensor);
  EXPECT_EQ(w->ints, (std::vector<int64_t>{1, 2, 2, 2, 1}));
  const auto& st = doc.at(w->items[0]);
  EXPECT_EQ(st.dtype, "float32");
  EXPECT_EQ(st.s, "0");
  EXPECT_EQ(st.i, 6);
}

TEST(PickleFix, StripsOnlyTheTrailingBuild) {
  // Protocol-2 pickle of OrderedDict([('a', 1)]) with state {'m': 2}, hand-assembled:
  // PROTO 2, GLOBAL collections OrderedDict, EMPTY_TUPLE, REDUCE, MARK, 'a', 1, SETITEMS,
  // EMPTY_DICT, 'm', 2, SETITEM, BUILD, STOP.
  std::string p = "\x80\x02" "ccollections\nOrderedDict\n" ")R(X\x01\x00\x00\x00" "aK\x01u"
                  "}X\x01\x00\x00\x00" "mK\x02s" "b."s;
  std::string want = "\x80\x02" "ccollections\nOrderedDict\n" ")R(X\x01\x00\x00\x00" "aK\x01u."s;
  EXPECT_EQ(runtime::stripTopLevelBuild(p), want);
  EXPECT_EQ(runtime::stripTopLevelBuild(want), want);  // nothing to strip
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02}"), Error);  // no STOP
  EXPECT_THROW(runtime::stripTopLevelBuild(std::string("\x80\x02\xff.", 4)), Error);
}

TEST(PickleFix, MalformedPicklesOfIssue16AreErrorsNotCrashes) {
  // TUPLE with no MARK used to read marks.back() of an empty vector.
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02t."s), Error);
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02" "1."s), Error);
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02" "e."s), Error);
  // A huge 8-byte length used to wrap the position around and loop forever.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02\x8d\xff\xff\xff\xff\xff\xff\xff\xff."s), Error);
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02\x8d\xf0\xff\xff\xff\xff\xff\xff\xff" "abc."s), Error);
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02X\xff\xff\xff\xff."s), Error);
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02\x95\x01"s), Error);  // FRAME cut short
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

# fuzz_checkpoint (included by tests/fuzz/CMakeLists.txt with TD_FUZZ_TARGET set): the checkpoint reader
# and what it needs besides td_fuzz_parsers: the config parser, the ZIP/SHA-256/pickle readers, and the
# system LibTorch (tensors), OpenSSL libcrypto and zlib.
find_package(Torch REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
target_sources(${TD_FUZZ_TARGET} PRIVATE
  ${TD_ROOT}/engine/runtime/checkpoint.cpp
  ${TD_ROOT}/engine/runtime/pickle_reader.cpp
  ${TD_ROOT}/engine/runtime/zip_archive.cpp
  ${TD_ROOT}/engine/runtime/sha256.cpp
  ${TD_ROOT}/engine/model/config.cpp)
target_link_libraries(${TD_FUZZ_TARGET} PRIVATE ${TORCH_LIBRARIES} OpenSSL::Crypto ZLIB::ZLIB)

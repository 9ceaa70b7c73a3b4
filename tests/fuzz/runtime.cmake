# td_fuzz_runtime: the checkpoint, ZIP, SHA-256 and pickle readers and the config parser, compiled once
# with the sanitizers for every target that needs them (fuzz_checkpoint.cmake, fuzz_pickle.cmake), linked
# with the system LibTorch (tensors), OpenSSL libcrypto and zlib.
if(NOT TARGET td_fuzz_runtime)
  find_package(Torch REQUIRED)
  find_package(OpenSSL REQUIRED)
  find_package(ZLIB REQUIRED)
  add_library(td_fuzz_runtime STATIC
    ${TD_ROOT}/engine/runtime/checkpoint.cpp
    ${TD_ROOT}/engine/runtime/pickle_reader.cpp
    ${TD_ROOT}/engine/runtime/pickle_fix.cpp
    ${TD_ROOT}/engine/runtime/zip_archive.cpp
    ${TD_ROOT}/engine/runtime/sha256.cpp
    ${TD_ROOT}/engine/model/config.cpp)
  target_compile_options(td_fuzz_runtime PRIVATE -fsanitize=fuzzer-no-link)
  target_link_libraries(td_fuzz_runtime PUBLIC td_fuzz_parsers ${TORCH_LIBRARIES} OpenSSL::Crypto ZLIB::ZLIB)
endif()
target_link_libraries(${TD_FUZZ_TARGET} PRIVATE td_fuzz_runtime)

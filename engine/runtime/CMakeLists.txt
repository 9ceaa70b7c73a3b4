# engine/runtime: checkpoints (data-only ZIP + JSON manifest; legacy LibTorch archives and Python
# state_dicts through a restricted unpickler) and the planner service.
find_package(OpenSSL REQUIRED)  # libcrypto: SHA-256 per tensor
find_package(ZLIB REQUIRED)     # CRC-32 and inflate for ZIP entries
add_library(td_engine_runtime STATIC checkpoint.cpp pickle_fix.cpp pickle_reader.cpp zip_archive.cpp sha256.cpp
            planner.cpp)
td_target_defaults(td_engine_runtime)
target_include_directories(td_engine_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_runtime PUBLIC td_engine_train td_engine_diffusion td_engine_model
                      PRIVATE OpenSSL::Crypto ZLIB::ZLIB)

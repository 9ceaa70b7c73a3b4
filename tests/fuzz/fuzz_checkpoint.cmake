# fuzz_checkpoint (included by tests/fuzz/CMakeLists.txt with TD_FUZZ_TARGET set): the checkpoint reader
# and what it needs besides td_fuzz_parsers (runtime.cmake).
include(${CMAKE_CURRENT_LIST_DIR}/runtime.cmake)

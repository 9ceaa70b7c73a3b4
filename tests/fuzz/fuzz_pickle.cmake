# fuzz_pickle (included by tests/fuzz/CMakeLists.txt with TD_FUZZ_TARGET set): the restricted unpickler
# and the BUILD-stripping opcode walker, from the runtime readers' library (runtime.cmake).
include(${CMAKE_CURRENT_LIST_DIR}/runtime.cmake)

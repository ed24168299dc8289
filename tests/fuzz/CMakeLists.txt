# libFuzzer targets: configure with clang and FACETUNE_FUZZ=ON (preset "fuzz").
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FACETUNE_FUZZ needs clang (cmake --preset fuzz)")
endif()
add_executable(draco_decode_fuzzer draco_decode_fuzzer.cc)
target_compile_options(draco_decode_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_options(draco_decode_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_libraries(draco_decode_fuzzer PRIVATE facetune_mesh ZLIB::ZLIB)

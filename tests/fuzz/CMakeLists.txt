# Fuzzing (docs/fuzzing.md). The request fuzzer's target
# (service_request_fuzzer.cc) builds two ways: as a libFuzzer binary in the
# clang preset "fuzz" (FACETUNE_FUZZ=ON), and with a plain main() as
# service_request_replay with any compiler, which the test suite runs over the
# checked-in corpus (corpus/service).

# The tiny bundle and the seed writer (no libFuzzer, no GoogleTest).
add_library(facetune_fuzz_testing STATIC tiny_bundle.cc service_seeds.cc)
target_link_libraries(facetune_fuzz_testing
  PUBLIC facetune_bundle facetune_mesh facetune_proto absl::statusor
  PRIVATE facetune_model facetune_nn facetune_topology torch facetune_warnings)

# The fuzz target's sources, for both binaries.
set(_service_fuzz_libs facetune_fuzz_testing facetune_server_lib
  facetune_bundle facetune_mesh facetune_proto gRPC::grpc++ absl::strings
  torch facetune_warnings)

add_executable(service_request_replay
  service_request_replay.cc service_request_fuzzer.cc)
target_link_libraries(service_request_replay PRIVATE ${_service_fuzz_libs})

if(FACETUNE_BUILD_TESTS)
  # Every checked-in input through the real service: no finding, and every
  # RPC answers OK at least once (the seeds still reach the model).
  add_test(NAME fuzz.service_corpus_replay
    COMMAND service_request_replay --require-ok
      ${CMAKE_CURRENT_SOURCE_DIR}/corpus/service)
endif()

if(FACETUNE_FUZZ)
  add_executable(draco_decode_fuzzer draco_decode_fuzzer.cc)
  target_compile_options(draco_decode_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_options(draco_decode_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_libraries(draco_decode_fuzzer PRIVATE facetune_mesh ZLIB::ZLIB)

  add_executable(service_request_fuzzer service_request_fuzzer.cc)
  target_compile_options(service_request_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_options(service_request_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_libraries(service_request_fuzzer PRIVATE ${_service_fuzz_libs})

  # The short run (ctest --preset fuzz): each RPC for
  # FACETUNE_FUZZ_SECONDS from the checked-in seeds; new inputs go to the
  # build tree, never into the source tree. scripts/fuzz-smoke.sh runs longer.
  set(FACETUNE_FUZZ_SECONDS 10 CACHE STRING
    "Seconds per RPC of the ctest fuzz runs")
  foreach(rpc Encode Decode Transfer Neutralize Interpolate GenerateRig
      ListModels GetModel)
    set(_work ${CMAKE_CURRENT_BINARY_DIR}/corpus/service/${rpc})
    file(MAKE_DIRECTORY ${_work})
    add_test(NAME fuzz.service.${rpc}
      COMMAND service_request_fuzzer ${_work}
        ${CMAKE_CURRENT_SOURCE_DIR}/corpus/service/${rpc}
        -max_total_time=${FACETUNE_FUZZ_SECONDS} -timeout=10
        -rss_limit_mb=4096 -max_len=32768
        -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/service-${rpc}-)
    set_tests_properties(fuzz.service.${rpc} PROPERTIES
      ENVIRONMENT "FACETUNE_FUZZ_RPC=${rpc}"
      TIMEOUT 300)
  endforeach()
endif()

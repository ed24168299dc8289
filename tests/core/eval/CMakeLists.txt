# tests for core/eval
facetune_test(deformation_transfer_test
  SOURCES deformation_transfer_test.cc
  LIBS facetune_deformation_transfer facetune_mesh)

if(FACETUNE_BUILD_BENCH)
  # The top level finds benchmark after tests/ is added; find it here too.
  find_package(benchmark CONFIG REQUIRED)
  add_executable(deformation_transfer_bench deformation_transfer_bench.cc)
  target_link_libraries(deformation_transfer_bench PRIVATE
    facetune_deformation_transfer facetune_mesh facetune_testing_data
    benchmark::benchmark facetune_warnings)
endif()

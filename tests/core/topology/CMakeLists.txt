# tests for core/topology
facetune_test(spiral_test SOURCES spiral_test.cc LIBS facetune_topology)
facetune_test(hierarchy_test SOURCES hierarchy_test.cc LIBS facetune_topology)
facetune_test(laplacian_test SOURCES laplacian_test.cc LIBS facetune_topology)
facetune_test(topology_serialize_test SOURCES serialize_test.cc
  LIBS facetune_topology ZLIB::ZLIB)

if(FACETUNE_BUILD_BENCH)
  # The top level finds Google Benchmark only after tests/; find it here too
  # (an imported target local to this directory).
  find_package(benchmark CONFIG REQUIRED)
  add_executable(topology_bench topology_bench.cc)
  target_link_libraries(topology_bench PRIVATE facetune_topology
    facetune_testing_data benchmark::benchmark facetune_warnings)
endif()
